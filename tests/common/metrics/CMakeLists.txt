rgmt_test(metrics_test SOURCES metrics_test.cc LIBS rgmt::metrics)
