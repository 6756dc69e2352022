add_library(rgmt_motion
  csv_reader.cc
  import.cc
  library.cc
  motion_view.cc
  quat.cc
  stats.cc
  synthetic.cc
)
add_library(rgmt::motion ALIAS rgmt_motion)
target_link_libraries(rgmt_motion PUBLIC rgmt::proto rgmt::sim rgmt::util)
