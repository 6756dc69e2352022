// The policy network's configuration (rgmt.config.PolicyConfig) and the observation sizes
// the environment fixes (PolicyIo), with the paper's defaults and their validation.
//
// Defaults (Table "Architecture and Optimization Hyperparameters"; where the paper is silent
// the proto's defaults): state encoder [64, 128, 64], action encoder [29, 64, 64], command
// encoder [38, 128, 64], actor hidden [1024, 1024, 512, 256], critic hidden
// [1024, 1024, 512, 512], ELU; history encoder 2 pre-LN transformer blocks, 4 heads,
// feed-forward 128; cross-attention 4 heads; FSQ 2 tokens x 32 dims, 7 levels.
#ifndef RGMT_COMMON_NN_POLICY_CONFIG_H_
#define RGMT_COMMON_NN_POLICY_CONFIG_H_

#include "common/nn/gemm.h"
#include "common/util/status.h"
#include "proto/config.pb.h"

namespace rgmt::nn {

// The sizes the environment defines (Sec. "Control Interface"); the paper's by default.
// One sample of the actor's input is a flat vector [o_hist | a_hist | ref]:
//   o_hist: history_length frames of prop_dim, oldest first, the last is o_t
//   a_hist: history_length frames of action_dim, oldest first, the last is a_{t-1}
//           (frame k is the action executed before o_hist frame k)
//   ref:    ref_tokens frames of ref_dim, t-L .. t+L
// For the defaults: o_hist [0, 640), a_hist [640, 930), ref [930, 1728).
struct PolicyIo {
  int history_length = 10;  // H
  int ref_tokens = 21;      // 2L + 1
  int prop_dim = 64;        // o_prop per frame
  int action_dim = 29;      // action size (and the actor's output size)
  int ref_dim = 38;         // reference-command token size

  int o_hist_offset() const { return 0; }
  int a_hist_offset() const { return history_length * prop_dim; }
  int ref_offset() const { return a_hist_offset() + history_length * action_dim; }
  // Offsets of o_t and a_{t-1} (the last frames).
  int o_t_offset() const { return (history_length - 1) * prop_dim; }
  int a_prev_offset() const { return a_hist_offset() + (history_length - 1) * action_dim; }
  int obs_dim() const { return ref_offset() + ref_tokens * ref_dim; }
};

// Fills every empty repeated dims field with the paper's and sets every optional field to
// its (default or given) value, so two configs of the same network compare equal field by
// field. Idempotent.
void ApplyPolicyDefaults(config::PolicyConfig* config);

// Checks `config` (defaults applied) against itself and `io`. Errors (kInvalidArgument) name
// the field, the value and the rule, e.g.
//   "policy.state_encoder_dims[0] (63) must be 64 (the o_prop size)".
Status ValidatePolicyConfig(const config::PolicyConfig& config, const PolicyIo& io);

// Checks the sizes in `io` (all >= 1).
Status ValidatePolicyIo(const PolicyIo& io);

// runtime.gemm_backend and runtime.learner_precision in nn's terms (gemm.h).
GemmBackend GemmBackendOf(const config::RuntimeConfig& runtime);
GemmPrecision LearnerPrecisionOf(const config::RuntimeConfig& runtime);

}  // namespace rgmt::nn

#endif  // RGMT_COMMON_NN_POLICY_CONFIG_H_
