add_library(rgmt_metrics_log
  crc32c.cc
  csv_logger.cc
  event_reader.cc
  event_writer.cc
  metrics_logger.cc
  tfrecord.cc
)
add_library(rgmt::metrics_log ALIAS rgmt_metrics_log)
target_link_libraries(rgmt_metrics_log PUBLIC rgmt::proto rgmt::util)
