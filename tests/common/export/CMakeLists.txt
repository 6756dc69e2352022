# The ONNX export against the real tools: Debian's python3-onnx (the system interpreter, not
# a pyenv one) and npm onnxruntime-node (deploy/test.sh installs it into build/npm).
rgmt_test(export_test
  SOURCES onnx_export_test.cc
  LIBS rgmt::export rgmt::env rgmt::motion rgmt::config rgmt::nn rgmt::util
  LABELS onnx)
find_program(RGMT_SYSTEM_PYTHON3 python3 PATHS /usr/bin NO_DEFAULT_PATH)
target_compile_definitions(export_test PRIVATE
  RGMT_SYSTEM_PYTHON3="${RGMT_SYSTEM_PYTHON3}"
  RGMT_NODE_MODULES="${CMAKE_BINARY_DIR}/npm/node_modules"
  RGMT_EXPORT_TOOLS="${CMAKE_SOURCE_DIR}/tests/export"
  RGMT_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
