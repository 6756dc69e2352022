# The run's wire protocol (proto/messages.proto over common/bus): checks, packing, liveness,
# and the shared front of the process mains.
add_library(rgmt_protocol process.cc protocol.cc)
add_library(rgmt::protocol ALIAS rgmt_protocol)
target_link_libraries(rgmt_protocol PUBLIC rgmt::bus rgmt::config rgmt::motion rgmt::proto rgmt::util)
