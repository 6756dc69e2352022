#include "common/nn/policy_config.h"

#include <string>
#include <vector>

namespace rgmt::nn {
namespace {

using RepeatedDims = google::protobuf::RepeatedField<int32_t>;

void FillIfEmpty(RepeatedDims* dims, std::initializer_list<int> values) {
  if (dims->empty()) {
    for (int v : values) dims->Add(v);
  }
}

std::string Field(const char* name) { return std::string("policy.") + name; }

std::string Element(const char* name, int i) { return Field(name) + "[" + std::to_string(i) + "]"; }

Status CheckDims(const char* name, const RepeatedDims& dims, int min_size) {
  if (dims.size() < min_size) {
    return InvalidArgumentError(Field(name) + " has " + std::to_string(dims.size()) +
                                " entries, must have >= " + std::to_string(min_size));
  }
  for (int i = 0; i < dims.size(); ++i) {
    if (dims[i] < 1) {
      return InvalidArgumentError(Element(name, i) + " (" + std::to_string(dims[i]) +
                                  ") must be >= 1");
    }
  }
  return OkStatus();
}

Status CheckFirst(const char* name, const RepeatedDims& dims, int want, const char* what) {
  if (dims[0] != want) {
    return InvalidArgumentError(Element(name, 0) + " (" + std::to_string(dims[0]) + ") must be " +
                                std::to_string(want) + " (the " + what + ")");
  }
  return OkStatus();
}

Status CheckRange(const char* name, int64_t value, int64_t lo, int64_t hi) {
  if (value < lo || value > hi) {
    return InvalidArgumentError(Field(name) + " (" + std::to_string(value) + ") must be in [" +
                                std::to_string(lo) + ", " + std::to_string(hi) + "]");
  }
  return OkStatus();
}

}  // namespace

void ApplyPolicyDefaults(config::PolicyConfig* c) {
  FillIfEmpty(c->mutable_state_encoder_dims(), {64, 128, 64});
  FillIfEmpty(c->mutable_action_encoder_dims(), {29, 64, 64});
  FillIfEmpty(c->mutable_command_encoder_dims(), {38, 128, 64});
  FillIfEmpty(c->mutable_actor_hidden_dims(), {1024, 1024, 512, 256});
  FillIfEmpty(c->mutable_critic_hidden_dims(), {1024, 1024, 512, 512});
  c->set_activation(c->activation());
  c->set_history_layers(c->history_layers());
  c->set_history_heads(c->history_heads());
  c->set_history_ff_dim(c->history_ff_dim());
  c->set_cross_attention_heads(c->cross_attention_heads());
  c->set_fsq_tokens(c->fsq_tokens());
  c->set_fsq_token_dim(c->fsq_token_dim());
  c->set_fsq_levels(c->fsq_levels());
  c->set_init_noise_std(c->init_noise_std());
  c->set_unified_encoder(c->unified_encoder());
  c->set_use_fsq(c->use_fsq());
}

Status ValidatePolicyIo(const PolicyIo& io) {
  const std::pair<const char*, int> sizes[] = {{"history_length", io.history_length},
                                               {"ref_tokens", io.ref_tokens},
                                               {"prop_dim", io.prop_dim},
                                               {"action_dim", io.action_dim},
                                               {"ref_dim", io.ref_dim}};
  for (const auto& [name, value] : sizes) {
    if (value < 1) {
      return InvalidArgumentError(std::string("policy io ") + name + " (" + std::to_string(value) +
                                  ") must be >= 1");
    }
  }
  return OkStatus();
}

Status ValidatePolicyConfig(const config::PolicyConfig& c, const PolicyIo& io) {
  RGMT_RETURN_IF_ERROR(ValidatePolicyIo(io));
  RGMT_RETURN_IF_ERROR(CheckDims("state_encoder_dims", c.state_encoder_dims(), 2));
  RGMT_RETURN_IF_ERROR(CheckDims("action_encoder_dims", c.action_encoder_dims(), 2));
  RGMT_RETURN_IF_ERROR(CheckDims("command_encoder_dims", c.command_encoder_dims(), 2));
  RGMT_RETURN_IF_ERROR(CheckDims("actor_hidden_dims", c.actor_hidden_dims(), 1));
  RGMT_RETURN_IF_ERROR(CheckDims("critic_hidden_dims", c.critic_hidden_dims(), 1));
  RGMT_RETURN_IF_ERROR(
      CheckFirst("state_encoder_dims", c.state_encoder_dims(), io.prop_dim, "o_prop size"));
  RGMT_RETURN_IF_ERROR(
      CheckFirst("action_encoder_dims", c.action_encoder_dims(), io.action_dim, "action size"));
  RGMT_RETURN_IF_ERROR(CheckFirst("command_encoder_dims", c.command_encoder_dims(), io.ref_dim,
                                  "reference token size"));
  const int token = c.state_encoder_dims(c.state_encoder_dims_size() - 1);
  const std::pair<const char*, const RepeatedDims*> others[] = {
      {"action_encoder_dims", &c.action_encoder_dims()},
      {"command_encoder_dims", &c.command_encoder_dims()}};
  for (const auto& [name, dims] : others) {
    const int last = dims->size() - 1;
    if ((*dims)[last] != token && !(c.unified_encoder() && dims == &c.action_encoder_dims())) {
      return InvalidArgumentError(Element(name, last) + " (" + std::to_string((*dims)[last]) +
                                  ") must equal policy.state_encoder_dims[" +
                                  std::to_string(c.state_encoder_dims_size() - 1) + "] (" +
                                  std::to_string(token) + ") (the token size)");
    }
  }
  if (c.activation() == config::ACTIVATION_UNSET) {
    return InvalidArgumentError("policy.activation must be set");
  }
  RGMT_RETURN_IF_ERROR(CheckRange("history_layers", c.history_layers(), 1, 16));
  RGMT_RETURN_IF_ERROR(CheckRange("history_heads", c.history_heads(), 1, token));
  RGMT_RETURN_IF_ERROR(CheckRange("history_ff_dim", c.history_ff_dim(), 1, 1 << 16));
  RGMT_RETURN_IF_ERROR(CheckRange("cross_attention_heads", c.cross_attention_heads(), 1, token));
  const std::pair<const char*, int> heads[] = {
      {"history_heads", c.history_heads()}, {"cross_attention_heads", c.cross_attention_heads()}};
  for (const auto& [name, h] : heads) {
    if (token % h != 0) {
      return InvalidArgumentError(Field(name) + " (" + std::to_string(h) +
                                  ") must divide the token size " + std::to_string(token));
    }
  }
  if (c.use_fsq()) {
    RGMT_RETURN_IF_ERROR(CheckRange("fsq_tokens", c.fsq_tokens(), 1, token));
    RGMT_RETURN_IF_ERROR(CheckRange("fsq_token_dim", c.fsq_token_dim(), 1, token));
    RGMT_RETURN_IF_ERROR(CheckRange("fsq_levels", c.fsq_levels(), 2, 256));
    if (c.fsq_tokens() * c.fsq_token_dim() != token) {
      return InvalidArgumentError("policy.fsq_tokens * policy.fsq_token_dim (" +
                                  std::to_string(c.fsq_tokens()) + " * " +
                                  std::to_string(c.fsq_token_dim()) +
                                  ") must equal the token size " + std::to_string(token));
    }
  }
  if (!(c.init_noise_std() > 0)) {
    return InvalidArgumentError("policy.init_noise_std (" + std::to_string(c.init_noise_std()) +
                                ") must be > 0");
  }
  return OkStatus();
}

GemmBackend GemmBackendOf(const config::RuntimeConfig& runtime) {
  return runtime.gemm_backend() == config::GEMM_EIGEN ? GemmBackend::kEigen : GemmBackend::kOneDnn;
}

GemmPrecision LearnerPrecisionOf(const config::RuntimeConfig& runtime) {
  return runtime.learner_precision() == config::BF16 ? GemmPrecision::kBf16 : GemmPrecision::kFp32;
}

}  // namespace rgmt::nn
