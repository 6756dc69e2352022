rgmt_test(learner_test
  SOURCES adaptive_kl_test.cc gae_test.cc minibatch_test.cc pace_test.cc ppo_learner_test.cc
          rollout_storage_test.cc star_test.cc star_json_test.cc tiny_learner.cc
  LIBS rgmt::learner rgmt::config)
# Add() compiled here with EIGEN_RUNTIME_NO_MALLOC, so the test can forbid Eigen's heap.
rgmt_test(learner_storage_nomalloc_test
  SOURCES rollout_storage_nomalloc_test.cc ../../learner/rollout_storage.cc
  LIBS rgmt::util Eigen3::Eigen)
if(TARGET learner_storage_nomalloc_test)
  target_compile_definitions(learner_storage_nomalloc_test PRIVATE EIGEN_RUNTIME_NO_MALLOC)
endif()
# PPO learns a MuJoCo pendulum swing-up (< 2 min on one core in Release).
rgmt_test(ppo_learns_test SOURCES ppo_learns_test.cc LIBS rgmt::learner rgmt::sim)
if(TARGET ppo_learns_test)
  target_compile_definitions(ppo_learns_test PRIVATE
    RGMT_PENDULUM_XML="${CMAKE_CURRENT_SOURCE_DIR}/assets/pendulum.xml")
endif()
# The learner's MPI ranks: the probe runs under mpirun; the test compares its outputs.
add_executable(learner_ranks_probe learner_ranks_probe.cc tiny_learner.cc)
target_link_libraries(learner_ranks_probe PRIVATE rgmt::learner rgmt::config)
set_target_properties(learner_ranks_probe PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${RGMT_TEST_BIN_DIR})
rgmt_test(learner_ranks_test SOURCES learner_ranks_test.cc LIBS rgmt::learner LABELS mpi)
if(TARGET learner_ranks_test)
  target_compile_definitions(learner_ranks_test PRIVATE RGMT_TEST_BIN_DIR="${RGMT_TEST_BIN_DIR}")
  add_dependencies(learner_ranks_test learner_ranks_probe)
endif()
