# Checkpoints read back: stratification into D_m / D_c, the run report (HTML + SVG), and
# rgmt render (MuJoCo's renderer in a software GL context, Debian's libosmesa6-dev; videos
# through an ffmpeg child process).
add_library(rgmt_analysis stratify.cc eval_table.cc report.cc render.cc svg.cc)
add_library(rgmt::analysis ALIAS rgmt_analysis)
find_library(RGMT_OSMESA OSMesa REQUIRED)
find_path(RGMT_OSMESA_INCLUDE GL/osmesa.h REQUIRED)
target_include_directories(rgmt_analysis PRIVATE ${RGMT_OSMESA_INCLUDE})
target_link_libraries(rgmt_analysis PRIVATE ${RGMT_OSMESA})
target_link_libraries(rgmt_analysis PUBLIC rgmt::config rgmt::env rgmt::eval rgmt::metrics
                      rgmt::metrics_log rgmt::motion rgmt::nn rgmt::sim rgmt::store rgmt::util)
