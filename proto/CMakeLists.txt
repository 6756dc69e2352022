# Generated C++ for every .proto here, in one library; includes are "proto/x.pb.h".
set(RGMT_PROTOS options.proto config.proto motion.proto tensorboard.proto messages.proto learner_ranks.proto)
set(RGMT_PROTO_SRCS)
set(RGMT_PROTO_HDRS)
foreach(proto ${RGMT_PROTOS})
  get_filename_component(name ${proto} NAME_WE)
  set(src ${CMAKE_BINARY_DIR}/proto/${name}.pb.cc)
  set(hdr ${CMAKE_BINARY_DIR}/proto/${name}.pb.h)
  add_custom_command(
    OUTPUT ${src} ${hdr}
    COMMAND protobuf::protoc --cpp_out=${CMAKE_BINARY_DIR} -I ${CMAKE_SOURCE_DIR}
            ${CMAKE_SOURCE_DIR}/proto/${proto}
    DEPENDS ${CMAKE_SOURCE_DIR}/proto/${proto} protobuf::protoc
    COMMENT "protoc proto/${proto}")
  list(APPEND RGMT_PROTO_SRCS ${src})
  list(APPEND RGMT_PROTO_HDRS ${hdr})
endforeach()
add_library(rgmt_proto ${RGMT_PROTO_SRCS} ${RGMT_PROTO_HDRS})
add_library(rgmt::proto ALIAS rgmt_proto)
target_include_directories(rgmt_proto PUBLIC ${CMAKE_BINARY_DIR} ${Protobuf_INCLUDE_DIRS})
target_link_libraries(rgmt_proto PUBLIC protobuf::libprotobuf)
target_compile_options(rgmt_proto PRIVATE -w)
