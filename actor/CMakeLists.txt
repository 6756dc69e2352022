add_library(rgmt_actor actor_service.cc rollout_worker.cc)
add_library(rgmt::actor ALIAS rgmt_actor)
target_link_libraries(rgmt_actor PUBLIC rgmt::bus rgmt::config rgmt::env rgmt::motion rgmt::nn rgmt::protocol rgmt::util)

add_executable(rgmt-actor main.cc)
target_link_libraries(rgmt-actor PRIVATE rgmt::actor)
install(TARGETS rgmt-actor RUNTIME DESTINATION bin)
