add_library(rgmt_learner
  adaptive_kl.cc
  gae.cc
  minibatch.cc
  ppo_learner.cc
  pace.cc
  rollout_storage.cc
  star.cc
  star_json.cc
)
add_library(rgmt::learner ALIAS rgmt_learner)
target_link_libraries(rgmt_learner PUBLIC rgmt::nn rgmt::proto rgmt::util Eigen3::Eigen)
