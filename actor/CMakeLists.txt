add_library(rgmt_actor rollout_worker.cc)
add_library(rgmt::actor ALIAS rgmt_actor)
target_link_libraries(rgmt_actor PUBLIC rgmt::env rgmt::nn rgmt::util)
