add_library(rgmt_coordinator coordinator.cc)
add_library(rgmt::coordinator ALIAS rgmt_coordinator)
target_link_libraries(rgmt_coordinator PUBLIC rgmt::bus rgmt::config rgmt::motion rgmt::protocol rgmt::sim
                      rgmt::store rgmt::util)

add_executable(rgmt-coordinator main.cc)
target_link_libraries(rgmt-coordinator PRIVATE rgmt::coordinator)
install(TARGETS rgmt-coordinator RUNTIME DESTINATION bin)
