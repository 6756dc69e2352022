add_library(rgmt_config config.cc variant.cc)
add_library(rgmt::config ALIAS rgmt_config)
target_link_libraries(rgmt_config PUBLIC rgmt::proto rgmt::util)
