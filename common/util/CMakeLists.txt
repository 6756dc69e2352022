add_library(rgmt_util
  files.cc
  flags.cc
  log.cc
  status.cc
)
add_library(rgmt::util ALIAS rgmt_util)
target_compile_definitions(rgmt_util PRIVATE
  RGMT_SOURCE_ASSETS_DIR="${RGMT_SOURCE_ASSETS_DIR}"
  RGMT_INSTALL_ASSETS_DIR="${RGMT_INSTALL_ASSETS_DIR}")
target_link_libraries(rgmt_util PUBLIC Threads::Threads)
