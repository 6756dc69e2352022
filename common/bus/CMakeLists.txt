# The message bus (DESIGN.md section 2): the only folder that includes Fast DDS headers.
find_package(OpenSSL REQUIRED COMPONENTS Crypto)  # security.cc: rgmt security init
add_library(rgmt_bus
  bus.cc
  bytes_type.cc
  dds_qos.cc
  fastdds_workarounds.cc
  dds_bus.cc
  in_memory_bus.cc
  make_bus.cc
  security.cc
  shm_cleanup.cc
)
add_library(rgmt::bus ALIAS rgmt_bus)
target_link_libraries(rgmt_bus
  PUBLIC rgmt::proto rgmt::util Threads::Threads
  PRIVATE fastrtps fastcdr OpenSSL::Crypto)
