if(NOT TARGET rgmt::motion OR NOT EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/motion_command.cc)
  message(STATUS "deploy: waiting for common/motion")
  return()
endif()
add_library(rgmt_deploy
  commands.cc
  config_command.cc
  motion_command.cc
)
add_library(rgmt::deploy ALIAS rgmt_deploy)
target_link_libraries(rgmt_deploy PUBLIC rgmt::config rgmt::motion rgmt::sim rgmt::util)

add_executable(rgmt rgmt_main.cc)
target_link_libraries(rgmt PRIVATE rgmt::deploy)
install(TARGETS rgmt RUNTIME DESTINATION bin)
