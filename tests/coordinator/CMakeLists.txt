rgmt_test(coordinator_test SOURCES coordinator_test.cc LIBS rgmt::coordinator rgmt::config)
target_compile_definitions(coordinator_test PRIVATE RGMT_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
