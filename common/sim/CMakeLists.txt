add_library(rgmt_sim
  model.cc
  sampler.cc
)
add_library(rgmt::sim ALIAS rgmt_sim)
target_link_libraries(rgmt_sim PUBLIC mujoco::mujoco rgmt::proto rgmt::util)
