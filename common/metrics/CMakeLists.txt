add_library(rgmt_metrics metrics.cc)
add_library(rgmt::metrics ALIAS rgmt_metrics)
target_link_libraries(rgmt_metrics PUBLIC rgmt::util)
