rgmt_test(rollout_worker_test SOURCES rollout_worker_test.cc LIBS rgmt::actor rgmt::motion rgmt::nn rgmt::config)
target_compile_definitions(rollout_worker_test PRIVATE RGMT_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
