rgmt_test(metrics_log_test
  SOURCES crc32c_test.cc tfrecord_test.cc event_file_test.cc csv_logger_test.cc
          metrics_logger_test.cc
  LIBS rgmt::metrics_log)
