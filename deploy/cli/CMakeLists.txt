# The `rgmt` tool: one XMain per subcommand (commands.h); each parses its flags and calls a
# library (launch, robot, analysis or one of common/).
add_library(rgmt_cli
  commands.cc
  config_command.cc
  deploy_command.cc
  export_command.cc
  motion_command.cc
  node_command.cc
  pipeline_commands.cc
  render_command.cc
  report_command.cc
  security_command.cc
  stats_command.cc
  train_command.cc
)
add_library(rgmt::cli ALIAS rgmt_cli)
target_link_libraries(rgmt_cli PUBLIC rgmt::analysis rgmt::launch rgmt::robot rgmt::bus rgmt::config
                      rgmt::env rgmt::eval rgmt::export rgmt::metrics rgmt::motion rgmt::nn
                      rgmt::protocol rgmt::sim rgmt::store rgmt::util)

add_executable(rgmt rgmt_main.cc)
target_link_libraries(rgmt PRIVATE rgmt::cli)
# `rgmt train` starts these from beside itself.
add_dependencies(rgmt rgmt-actor rgmt-coordinator rgmt-learner)
install(TARGETS rgmt RUNTIME DESTINATION bin)
