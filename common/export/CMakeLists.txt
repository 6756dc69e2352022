# common/export: the actor as an ONNX model (onnx_export.h). The ONNX schema comes from
# Debian's libonnx-dev (its onnx.proto, compiled here with the project's protoc; the ONNX
# libraries themselves are not linked).
find_file(RGMT_ONNX_PROTO onnx.proto PATHS /usr/include/onnx /usr/local/include/onnx NO_DEFAULT_PATH
          DOC "ONNX's onnx.proto (Debian: libonnx-dev)")
if(NOT RGMT_ONNX_PROTO)
  message(FATAL_ERROR "onnx.proto not found: install libonnx-dev (deploy/install-deps.sh), or set RGMT_ONNX_PROTO")
endif()
get_filename_component(onnx_proto_dir ${RGMT_ONNX_PROTO} DIRECTORY)
set(onnx_gen ${CMAKE_BINARY_DIR}/gen/onnx)
add_custom_command(
  OUTPUT ${onnx_gen}/onnx.pb.cc ${onnx_gen}/onnx.pb.h
  COMMAND ${CMAKE_COMMAND} -E make_directory ${onnx_gen}
  COMMAND protobuf::protoc --cpp_out=${onnx_gen} -I ${onnx_proto_dir} ${RGMT_ONNX_PROTO}
  DEPENDS ${RGMT_ONNX_PROTO} protobuf::protoc
  COMMENT "protoc onnx.proto")
add_library(rgmt_onnx_proto ${onnx_gen}/onnx.pb.cc)
target_include_directories(rgmt_onnx_proto PUBLIC ${CMAKE_BINARY_DIR}/gen)
target_link_libraries(rgmt_onnx_proto PUBLIC protobuf::libprotobuf)
target_compile_options(rgmt_onnx_proto PRIVATE -w)

add_library(rgmt_export onnx_export.cc)
add_library(rgmt::export ALIAS rgmt_export)
target_compile_definitions(rgmt_export PRIVATE RGMT_VERSION="${PROJECT_VERSION}")
target_link_libraries(rgmt_export PUBLIC rgmt::nn rgmt::env rgmt::sim rgmt::config rgmt::util rgmt_onnx_proto)
