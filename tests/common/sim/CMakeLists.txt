rgmt_test(model_test SOURCES model_test.cc LIBS rgmt::sim)
