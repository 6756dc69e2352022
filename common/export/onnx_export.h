// The actor's deterministic forward as an ONNX model, for robot stacks that run ONNX Runtime,
// TensorRT or any other ONNX engine (BeyondMimic deploys its policies this way).
//
//   input  "obs"      float32 [batch, obs_dim]  the flat actor observation (env/layout.h)
//   output "actions"  float32 [batch, 29]       the action mean: PolicyT::ForwardInference
//
// The graph is the network of nn/policy.h, op for op in ONNX opset 17 (IR version 8): the
// running input normalisation (Sub, Mul, Clip), the encoders (MatMul + Add, the activation,
// LayerNorm written as ReduceMean / Sub / Mul / Sqrt / Reciprocal in rgmt's own order), the
// causal history transformer and the cross-attention (per-head MatMul, an additive -inf
// causal mask, Softmax), FSQ with its rounding (Tanh, Round: both round half to even), and
// the actor MLP. Weights are initializers named as the policy's tensors; a Linear's weight
// is stored as W^T ([in, out]) so that rows are samples. log_std is not exported (the
// deployed action is the mean).
//
// The model's metadata_props carry what a deploy stack needs, as BeyondMimic's exporter
// attaches them (comma-separated lists in joint order): joint_names, default_joint_pos,
// action_scale, joint_stiffness (Kp), joint_damping (Kd), effort_limit, action_clip,
// action_target (the formula), policy_rate_hz, physics_dt_s, decimation, the observation
// layout (observation_layout and its sizes), body_names, anchor_body_name, the FSQ settings,
// the run config (config, protobuf text) and rgmt_version.
#ifndef RGMT_COMMON_EXPORT_ONNX_EXPORT_H_
#define RGMT_COMMON_EXPORT_ONNX_EXPORT_H_

#include <string>
#include <utility>
#include <vector>

#include "common/nn/policy.h"
#include "common/util/status.h"
#include "proto/config.pb.h"

namespace rgmt::exporter {

inline constexpr int kOnnxOpset = 17;
inline constexpr int kOnnxIrVersion = 8;
inline constexpr const char* kOnnxInput = "obs";
inline constexpr const char* kOnnxOutput = "actions";

// The metadata_props of a policy exported with run config `cfg` (keys in the order written).
// kInvalidArgument when cfg's observation layout (history_length, ref_half_window) is not
// the one the policy was built for.
StatusOr<std::vector<std::pair<std::string, std::string>>> OnnxMetadata(
    const nn::Policy& policy, const config::RunConfig& cfg);

// The serialized ONNX ModelProto of `policy`'s forward (see above).
StatusOr<std::string> PolicyToOnnx(const nn::Policy& policy, const config::RunConfig& cfg);

// PolicyToOnnx written to `path` atomically (no half-written file on failure).
Status ExportPolicyOnnx(const nn::Policy& policy, const config::RunConfig& cfg,
                        const std::string& path);

}  // namespace rgmt::exporter

#endif  // RGMT_COMMON_EXPORT_ONNX_EXPORT_H_
