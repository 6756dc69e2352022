rgmt_test(motion_test
  SOURCES csv_reader_test.cc import_test.cc library_test.cc stats_test.cc synthetic_test.cc
          shared_motions_test.cc
  LIBS rgmt::motion)
