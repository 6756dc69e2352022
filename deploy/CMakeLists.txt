add_library(rgmt_deploy
  commands.cc
  config_command.cc
  deploy_command.cc
  export_command.cc
  launcher.cc
  supervisor.cc
  motion_command.cc
  node.cc
  node_command.cc
  pipeline_commands.cc
  policy_runner.cc
  render.cc
  render_command.cc
  report.cc
  report_command.cc
  security_command.cc
  stats_command.cc
  stratify.cc
  stream_source.cc
  svg.cc
  train_command.cc
  trainer.cc
)
add_library(rgmt::deploy ALIAS rgmt_deploy)
# The deploy runner's reference buffer alone (the live mocap stream's fuzz target links it).
add_library(rgmt_reference reference_stream.cc)
add_library(rgmt::reference ALIAS rgmt_reference)
target_link_libraries(rgmt_reference PUBLIC rgmt::sim rgmt::util)
# rgmt render: MuJoCo's renderer in a software GL context (Debian's libosmesa6-dev).
find_library(RGMT_OSMESA OSMesa REQUIRED)
find_path(RGMT_OSMESA_INCLUDE GL/osmesa.h REQUIRED)
target_include_directories(rgmt_deploy PRIVATE ${RGMT_OSMESA_INCLUDE})
target_link_libraries(rgmt_deploy PRIVATE ${RGMT_OSMESA})
target_link_libraries(rgmt_deploy PUBLIC rgmt::reference rgmt::actor rgmt::bus rgmt::config rgmt::coordinator rgmt::env rgmt::eval rgmt::export rgmt::learner rgmt::metrics
                      rgmt::metrics_log rgmt::motion rgmt::protocol rgmt::nn rgmt::sim rgmt::store rgmt::util)

add_executable(rgmt rgmt_main.cc)
target_link_libraries(rgmt PRIVATE rgmt::deploy)
# `rgmt train` starts these from beside itself.
add_dependencies(rgmt rgmt-actor rgmt-coordinator rgmt-learner)
install(TARGETS rgmt RUNTIME DESTINATION bin)

# The shipped motion library, built from the committed CSVs (rgmt motion generate writes them).
set(RGMT_SHIPPED_MOTION_CSVS
  ${RGMT_SOURCE_ASSETS_DIR}/motions/arm_swing.csv
  ${RGMT_SOURCE_ASSETS_DIR}/motions/small_jump.csv
  ${RGMT_SOURCE_ASSETS_DIR}/motions/squat.csv
  ${RGMT_SOURCE_ASSETS_DIR}/motions/stand.csv
  ${RGMT_SOURCE_ASSETS_DIR}/motions/walk_in_place.csv
)
set(RGMT_SHIPPED_MOTIONLIB ${CMAKE_BINARY_DIR}/assets/motions/shipped.motionlib)
add_custom_command(
  OUTPUT ${RGMT_SHIPPED_MOTIONLIB}
  COMMAND ${CMAKE_COMMAND} -E make_directory ${CMAKE_BINARY_DIR}/assets/motions
  COMMAND rgmt motion import ${RGMT_SHIPPED_MOTION_CSVS} -o ${RGMT_SHIPPED_MOTIONLIB}
          --fps 50 --source synthetic
  DEPENDS rgmt ${RGMT_SHIPPED_MOTION_CSVS}
  COMMENT "rgmt motion import -> assets/motions/shipped.motionlib")
add_custom_target(rgmt_shipped_motions ALL DEPENDS ${RGMT_SHIPPED_MOTIONLIB})
install(FILES ${RGMT_SHIPPED_MOTIONLIB} DESTINATION share/rgmt/assets/motions)
