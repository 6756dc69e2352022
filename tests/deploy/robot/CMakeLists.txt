rgmt_test(reference_stream_test SOURCES reference_stream_test.cc LIBS rgmt::reference)
rgmt_test(policy_runner_test SOURCES policy_runner_test.cc LIBS rgmt::robot rgmt::config rgmt::motion)
target_compile_definitions(policy_runner_test PRIVATE RGMT_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
