rgmt_test(evaluate_test SOURCES evaluate_test.cc LIBS rgmt::eval rgmt::config)
target_compile_definitions(evaluate_test PRIVATE RGMT_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
