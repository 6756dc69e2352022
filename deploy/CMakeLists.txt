# deploy/ by job, one library each (docs/architecture in README "Layout"):
#   robot/     the policy on a robot or a live mocap stream (no training code)
#   analysis/  stratification, the run report and its renders (the only OSMesa user)
#   launch/    running training: the in-process trainer, the process launcher, supervision,
#              cluster nodes
#   cli/       the `rgmt` tool: each subcommand parses its flags and calls one of the above
add_subdirectory(robot)
add_subdirectory(analysis)
add_subdirectory(launch)
add_subdirectory(cli)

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
