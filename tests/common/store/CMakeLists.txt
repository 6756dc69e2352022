rgmt_test(run_db_test SOURCES run_db_test.cc LIBS rgmt::store)
rgmt_test(run_db_concurrency_test SOURCES run_db_concurrency_test.cc LIBS rgmt::store)
rgmt_test(store_format_test SOURCES format_test.cc LIBS rgmt::store)
