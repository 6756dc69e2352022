rgmt_test(protocol_test SOURCES protocol_test.cc LIBS rgmt::protocol)
