add_library(rgmt_env
  env.cc
  observation.cc
  randomization.cc
  reward.cc
)
add_library(rgmt::env ALIAS rgmt_env)
target_link_libraries(rgmt_env PUBLIC rgmt::motion rgmt::sim rgmt::proto rgmt::util Eigen3::Eigen)
