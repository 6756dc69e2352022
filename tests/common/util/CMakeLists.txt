rgmt_test(util_test SOURCES status_test.cc files_test.cc flags_test.cc LIBS rgmt::util)
