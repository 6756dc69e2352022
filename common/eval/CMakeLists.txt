add_library(rgmt_eval evaluate.cc)
add_library(rgmt::eval ALIAS rgmt_eval)
target_link_libraries(rgmt_eval PUBLIC rgmt::env rgmt::metrics rgmt::motion rgmt::nn rgmt::proto rgmt::util)
