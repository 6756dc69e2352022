add_library(rgmt_learner
  adaptive_kl.cc
  gae.cc
  learner_ranks.cc
  learner_service.cc
  minibatch.cc
  ppo_learner.cc
  pace.cc
  rollout_storage.cc
  star.cc
  star_json.cc
  update_engine.cc
)
add_library(rgmt::learner ALIAS rgmt_learner)
target_link_libraries(rgmt_learner PUBLIC rgmt::bus rgmt::config rgmt::env rgmt::eval rgmt::metrics_log rgmt::motion
                      rgmt::nn rgmt::protocol rgmt::proto rgmt::store rgmt::util Eigen3::Eigen)
if(MPI_CXX_FOUND)
  target_compile_definitions(rgmt_learner PUBLIC RGMT_HAVE_MPI=1)
  target_link_libraries(rgmt_learner PUBLIC MPI::MPI_CXX)
endif()
if(OpenMP_CXX_FOUND)
  target_link_libraries(rgmt_learner PUBLIC OpenMP::OpenMP_CXX)
endif()

add_executable(rgmt-learner main.cc)
target_link_libraries(rgmt-learner PRIVATE rgmt::learner)
install(TARGETS rgmt-learner RUNTIME DESTINATION bin)
