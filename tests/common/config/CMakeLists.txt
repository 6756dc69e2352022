rgmt_test(config_test SOURCES config_test.cc LIBS rgmt::config)
target_compile_definitions(config_test PRIVATE RGMT_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
