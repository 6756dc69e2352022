#include "common/export/onnx_export.h"

#include <cmath>
#include <cstring>
#include <limits>
#include <map>
#include <numbers>
#include <sstream>

#include "common/config/config.h"
#include "common/env/env.h"
#include "common/env/layout.h"
#include "common/sim/model.h"
#include "common/util/files.h"
#include "onnx/onnx.pb.h"

#ifndef RGMT_VERSION
#define RGMT_VERSION "unknown"
#endif

namespace rgmt::exporter {
namespace {

using nn::Index;

std::string Join(const auto& values) {
  std::ostringstream out;
  out.precision(9);
  bool first = true;
  for (const auto& v : values) {
    if (!first) out << ",";
    out << v;
    first = false;
  }
  return out.str();
}

// Builds an ONNX graph: fresh value names, initializers, nodes. Every method returns the name
// of the value it defines.
class Graph {
 public:
  Graph(onnx::GraphProto* graph, const nn::Policy& policy) : g_(graph), policy_(policy) {}

  // An initializer holding the policy tensor `tensor`; dims must cover its size.
  std::string Param(const std::string& tensor, const std::vector<int64_t>& dims) {
    const nn::TensorSpec* spec = policy_.layout().Find(tensor);
    RGMT_CHECK(spec != nullptr) << "ONNX export: the policy has no tensor '" << tensor << "'";
    int64_t count = 1;
    for (int64_t d : dims) count *= d;
    RGMT_CHECK(count == spec->size())
        << "ONNX export: " << tensor << " has " << spec->size() << " values";
    return Floats(tensor, dims, policy_.params().data() + spec->offset);
  }
  std::string Floats(const std::string& name, const std::vector<int64_t>& dims, const float* data) {
    onnx::TensorProto* t = g_->add_initializer();
    t->set_name(Unique(name));
    t->set_data_type(onnx::TensorProto::FLOAT);
    int64_t count = 1;
    for (int64_t d : dims) {
      t->add_dims(d);
      count *= d;
    }
    t->set_raw_data(data, static_cast<size_t>(count) * sizeof(float));  // little-endian, as x86/ARM
    return t->name();
  }
  std::string Scalar(const std::string& name, float value) { return Floats(name, {}, &value); }
  std::string Ints(const std::string& name, const std::vector<int64_t>& values) {
    onnx::TensorProto* t = g_->add_initializer();
    t->set_name(Unique(name));
    t->set_data_type(onnx::TensorProto::INT64);
    t->add_dims(static_cast<int64_t>(values.size()));
    for (int64_t v : values) t->add_int64_data(v);
    return t->name();
  }

  // One node with a single output named after `hint`.
  std::string Op(const std::string& op, const std::vector<std::string>& inputs,
                 const std::string& hint, const std::vector<onnx::AttributeProto>& attrs = {},
                 const std::string& output = "") {
    onnx::NodeProto* n = g_->add_node();
    n->set_op_type(op);
    const std::string out = output.empty() ? Unique(hint) : output;
    n->set_name(out + "/" + op);
    for (const std::string& i : inputs) n->add_input(i);
    n->add_output(out);
    for (const onnx::AttributeProto& a : attrs) *n->add_attribute() = a;
    return out;
  }

  static onnx::AttributeProto IntAttr(const std::string& name, int64_t v) {
    onnx::AttributeProto a;
    a.set_name(name);
    a.set_type(onnx::AttributeProto::INT);
    a.set_i(v);
    return a;
  }
  static onnx::AttributeProto IntsAttr(const std::string& name, const std::vector<int64_t>& v) {
    onnx::AttributeProto a;
    a.set_name(name);
    a.set_type(onnx::AttributeProto::INTS);
    for (int64_t x : v) a.add_ints(x);
    return a;
  }
  static onnx::AttributeProto FloatAttr(const std::string& name, float v) {
    onnx::AttributeProto a;
    a.set_name(name);
    a.set_type(onnx::AttributeProto::FLOAT);
    a.set_f(v);
    return a;
  }

  // x[..., begin:end] along `axis`.
  std::string Slice(const std::string& x, int64_t begin, int64_t end, int64_t axis,
                    const std::string& hint) {
    return Op("Slice",
              {x, Ints(hint + ".starts", {begin}), Ints(hint + ".ends", {end}),
               Ints(hint + ".axes", {axis})},
              hint);
  }
  std::string Reshape(const std::string& x, const std::vector<int64_t>& shape,
                      const std::string& hint) {
    return Op("Reshape", {x, Ints(hint + ".shape", shape)}, hint);
  }

  // y = x W^T + b over the last axis of x (any rank).
  std::string Linear(const std::string& x, const std::string& name, Index in, Index out) {
    const std::string w =
        Param(name + ".weight", {in, out});  // column-major W (out x in) = row-major W^T
    const std::string b = Param(name + ".bias", {out});
    return Op("Add", {Op("MatMul", {x, w}, name + ".matmul"), b}, name);
  }
  std::string Activation(const std::string& x, config::Activation kind, const std::string& hint) {
    switch (kind) {
      case config::ELU:
        return Op("Elu", {x}, hint + ".elu", {FloatAttr("alpha", 1.0f)});
      case config::RELU:
        return Op("Relu", {x}, hint + ".relu");
      case config::TANH:
        return Op("Tanh", {x}, hint + ".tanh");
      case config::GELU: {
        // 0.5 x (1 + erf(x / sqrt 2)), as activation.cc (opset 17 has no Gelu).
        const std::string e =
            Op("Erf",
               {Op("Mul", {x, Scalar(hint + ".inv_sqrt2", std::numbers::sqrt2_v<float> / 2)},
                   hint + ".scaled")},
               hint + ".erf");
        const std::string one_plus =
            Op("Add", {e, Scalar(hint + ".one", 1.0f)}, hint + ".one_plus");
        return Op("Mul", {Op("Mul", {x, Scalar(hint + ".half", 0.5f)}, hint + ".half_x"), one_plus},
                  hint + ".gelu");
      }
      default:
        return x;
    }
  }
  // Mlp: Linear layers with the activation between them (not after the last).
  std::string Mlp(const std::string& x, const std::string& name, const std::vector<int>& dims,
                  config::Activation act) {
    std::string y = x;
    for (size_t i = 0; i + 1 < dims.size(); ++i) {
      const std::string layer = name + "." + std::to_string(i);
      y = Linear(y, layer, dims[i], dims[i + 1]);
      if (i + 2 < dims.size()) y = Activation(y, act, layer);
    }
    return y;
  }
  // LayerNorm over the last axis in layer_norm.cc's order: mean, centre, variance of the
  // centred values, reciprocal square root, scale, shift.
  std::string LayerNorm(const std::string& x, const std::string& name, float eps) {
    const auto axes = IntsAttr("axes", {-1});
    const std::string mean = Op("ReduceMean", {x}, name + ".mean", {axes, IntAttr("keepdims", 1)});
    const std::string xc = Op("Sub", {x, mean}, name + ".centred");
    const std::string var = Op("ReduceMean", {Op("Mul", {xc, xc}, name + ".square")}, name + ".var",
                               {axes, IntAttr("keepdims", 1)});
    const std::string rstd =
        Op("Reciprocal",
           {Op("Sqrt", {Op("Add", {var, Scalar(name + ".eps", eps)}, name + ".var_eps")},
               name + ".std")},
           name + ".rstd");
    const std::string xhat = Op("Mul", {xc, rstd}, name + ".xhat");
    const Index dim = policy_.layout().Find(name + ".weight")->rows;
    return Op("Add",
              {Op("Mul", {xhat, Param(name + ".weight", {dim})}, name + ".scaled"),
               Param(name + ".bias", {dim})},
              name);
  }
  // Multi-head attention (attention.cc): xq [B, tq, d], xkv [B, tk, d] -> [B, tq, d]. Causal:
  // query i sees keys 0 .. tk - tq + i.
  std::string Attention(const std::string& xq, const std::string& xkv, const std::string& name,
                        Index dim, int heads, Index tq, Index tk, bool causal) {
    const Index dh = dim / heads;
    const std::string q = Linear(xq, name + ".q", dim, dim);
    const std::string kv = Linear(xkv, name + ".kv", dim, 2 * dim);
    const std::string k = Slice(kv, 0, dim, 2, name + ".k");
    const std::string v = Slice(kv, dim, 2 * dim, 2, name + ".v");
    const std::string qh = Op("Transpose", {Reshape(q, {-1, tq, heads, dh}, name + ".q_heads")},
                              name + ".q_t", {IntsAttr("perm", {0, 2, 1, 3})});  // [B, h, tq, dh]
    const std::string kh = Op("Transpose", {Reshape(k, {-1, tk, heads, dh}, name + ".k_heads")},
                              name + ".k_t", {IntsAttr("perm", {0, 2, 3, 1})});  // [B, h, dh, tk]
    const std::string vh = Op("Transpose", {Reshape(v, {-1, tk, heads, dh}, name + ".v_heads")},
                              name + ".v_t", {IntsAttr("perm", {0, 2, 1, 3})});  // [B, h, tk, dh]
    std::string scores = Op("Mul",
                            {Op("MatMul", {qh, kh}, name + ".dots"),
                             Scalar(name + ".scale", 1.0f / std::sqrt(static_cast<float>(dh)))},
                            name + ".scores");
    if (causal && tq > 1) {
      std::vector<float> mask(static_cast<size_t>(tq * tk), 0.0f);
      for (Index i = 0; i < tq; ++i) {
        for (Index j = tk - tq + i + 1; j < tk; ++j)
          mask[i * tk + j] = -std::numeric_limits<float>::infinity();
      }
      scores = Op("Add", {scores, Floats(name + ".causal_mask", {tq, tk}, mask.data())},
                  name + ".masked");
    }
    const std::string probs = Op("Softmax", {scores}, name + ".probs", {IntAttr("axis", -1)});
    const std::string ctx = Op("MatMul", {probs, vh}, name + ".ctx_heads");  // [B, h, tq, dh]
    const std::string merged =
        Reshape(Op("Transpose", {ctx}, name + ".ctx_t", {IntsAttr("perm", {0, 2, 1, 3})}),
                {-1, tq, dim}, name + ".ctx");
    return Linear(merged, name + ".out", dim, dim);
  }

 private:
  std::string Unique(const std::string& hint) {
    const int n = used_[hint]++;
    return n == 0 ? hint : hint + "_" + std::to_string(n);
  }

  onnx::GraphProto* g_;
  const nn::Policy& policy_;
  std::map<std::string, int> used_;
};

std::vector<int> Dims(const google::protobuf::RepeatedField<int32_t>& field) {
  return std::vector<int>(field.begin(), field.end());
}

void SetTensorType(onnx::ValueInfoProto* v, const std::string& name, int64_t cols) {
  v->set_name(name);
  onnx::TypeProto::Tensor* t = v->mutable_type()->mutable_tensor_type();
  t->set_elem_type(onnx::TensorProto::FLOAT);
  t->mutable_shape()->add_dim()->set_dim_param("batch");
  t->mutable_shape()->add_dim()->set_dim_value(cols);
}

// The actor graph of nn/policy.h.
void BuildGraph(const nn::Policy& policy, onnx::GraphProto* gp) {
  const config::PolicyConfig& pc = policy.config();
  const nn::PolicyIo& io = policy.io();
  const config::Activation act = pc.activation();
  const Index h = io.history_length, p = io.prop_dim, a = io.action_dim, r = io.ref_tokens,
              gd = io.ref_dim;
  const Index dim = pc.state_encoder_dims(pc.state_encoder_dims_size() - 1);
  const float ln_eps = static_cast<float>(nn::kLayerNormEps);
  Graph g(gp, policy);
  gp->set_name("rgmt_policy");
  gp->set_doc_string("rgmt actor: action mean = pi(obs); see common/export/onnx_export.h");
  SetTensorType(gp->add_input(), kOnnxInput, io.obs_dim());
  SetTensorType(gp->add_output(), kOnnxOutput, a);
  const std::string obs = kOnnxInput;

  // History tokens [B, T, d].
  const std::string o_hist =
      g.Reshape(g.Slice(obs, io.o_hist_offset(), io.o_hist_offset() + h * p, 1, "o_hist"),
                {-1, h, p}, "o_hist_frames");
  const std::string a_hist =
      g.Reshape(g.Slice(obs, io.a_hist_offset(), io.a_hist_offset() + h * a, 1, "a_hist"),
                {-1, h, a}, "a_hist_frames");
  std::vector<int> state = Dims(pc.state_encoder_dims());
  std::string tokens;
  Index num_tokens = 0;
  if (pc.unified_encoder()) {
    state[0] = static_cast<int>(p + a);
    const std::string frames =
        g.Op("Concat", {o_hist, a_hist}, "frames", {Graph::IntAttr("axis", 2)});
    tokens = g.LayerNorm(g.Mlp(frames, "unified_encoder", state, act), "unified_norm", ln_eps);
    num_tokens = h;
  } else {
    const std::string zo =
        g.LayerNorm(g.Mlp(o_hist, "state_encoder", state, act), "state_norm", ln_eps);
    const std::string za =
        g.LayerNorm(g.Mlp(a_hist, "action_encoder", Dims(pc.action_encoder_dims()), act),
                    "action_norm", ln_eps);
    // [z^a_0, z^o_0, z^a_1, z^o_1, ...]
    const std::string axis2 = g.Ints("axis2", {2});
    const std::string pairs = g.Op(
        "Concat",
        {g.Op("Unsqueeze", {za, axis2}, "za_pairs"), g.Op("Unsqueeze", {zo, axis2}, "zo_pairs")},
        "token_pairs", {Graph::IntAttr("axis", 2)});
    num_tokens = 2 * h;
    tokens = g.Reshape(pairs, {-1, num_tokens, dim}, "tokens");
  }

  // The causal history encoder (transformer.cc); the last block computes the last token only.
  std::string x =
      g.Op("Add", {tokens, g.Param("history.pos", {num_tokens, dim})}, "history.embedded");
  const int layers = pc.history_layers();
  const std::vector<int> ff = {static_cast<int>(dim), pc.history_ff_dim(), static_cast<int>(dim)};
  for (int l = 0; l < layers; ++l) {
    const std::string b = "history." + std::to_string(l);
    const bool last = l == layers - 1;
    const std::string ln1 = g.LayerNorm(x, b + ".ln1", ln_eps);
    std::string x1;
    if (last) {
      const std::string aq = g.Slice(ln1, num_tokens - 1, num_tokens, 1, b + ".query");
      const std::string att =
          g.Attention(aq, ln1, b + ".attn", dim, pc.history_heads(), 1, num_tokens, true);
      x1 = g.Op("Add", {g.Slice(x, num_tokens - 1, num_tokens, 1, b + ".last"), att}, b + ".x1");
    } else {
      const std::string att =
          g.Attention(ln1, ln1, b + ".attn", dim, pc.history_heads(), num_tokens, num_tokens, true);
      x1 = g.Op("Add", {x, att}, b + ".x1");
    }
    x = g.Op("Add", {g.Mlp(g.LayerNorm(x1, b + ".ln2", ln_eps), b + ".ff", ff, act), x1},
             b + ".out");
  }
  const std::string h_t = g.LayerNorm(x, "history.ln_f", ln_eps);  // [B, 1, d]

  // Command tokens and the cross-attention.
  const std::string g_tok = g.Reshape(
      g.Slice(obs, io.ref_offset(), io.ref_offset() + r * gd, 1, "ref"), {-1, r, gd}, "ref_tokens");
  const std::string zg =
      g.Op("Add",
           {g.LayerNorm(g.Mlp(g_tok, "command_encoder", Dims(pc.command_encoder_dims()), act),
                        "command_norm", ln_eps),
            g.Param("command_pos", {r, dim})},
           "command_tokens");
  const std::string u = g.Reshape(
      g.Attention(h_t, zg, "cross", dim, pc.cross_attention_heads(), 1, r, false), {-1, dim}, "u");

  // The actor MLP over [N(o_t, a_{t-1}), FSQ(u)].
  std::string direct = g.Op("Concat",
                            {g.Slice(obs, io.o_t_offset(), io.o_t_offset() + p, 1, "o_t"),
                             g.Slice(obs, io.a_prev_offset(), io.a_prev_offset() + a, 1, "a_prev")},
                            "direct", {Graph::IntAttr("axis", 1)});
  if (policy.input_norm().dim() > 0) {
    const std::string centred =
        g.Op("Sub", {direct, g.Param("actor_input_norm.mean", {p + a})}, "norm.centred");
    const std::string scaled =
        g.Op("Mul", {centred, g.Param("actor_input_norm.inv_std", {p + a})}, "norm.scaled");
    const float clip = static_cast<float>(nn::kNormClip);
    direct = g.Op("Clip", {scaled, g.Scalar("norm.lo", -clip), g.Scalar("norm.hi", clip)}, "norm");
  }
  std::string code = u;
  if (pc.use_fsq()) {
    // fsq.cc: round(tanh(z + shift) half_l - offset) / floor(L / 2).
    const int levels = pc.fsq_levels();
    const double half_l = (levels - 1) * (1.0 + 1e-3) / 2.0;
    const double offset = levels % 2 == 0 ? 0.5 : 0.0;
    const std::string t = g.Op(
        "Tanh",
        {g.Op("Add", {u, g.Scalar("fsq.shift", static_cast<float>(std::atanh(offset / half_l)))},
              "fsq.shifted")},
        "fsq.tanh");
    const std::string bounded =
        g.Op("Sub",
             {g.Op("Mul", {t, g.Scalar("fsq.half_l", static_cast<float>(half_l))}, "fsq.scaled"),
              g.Scalar("fsq.offset", static_cast<float>(offset))},
             "fsq.bounded");
    code = g.Op("Mul",
                {g.Op("Round", {bounded}, "fsq.rounded"),
                 g.Scalar("fsq.inv_half_width", 1.0f / (levels / 2))},
                "fsq");
  }
  const std::string actor_in =
      g.Op("Concat", {direct, code}, "actor_in", {Graph::IntAttr("axis", 1)});
  std::vector<int> actor = {static_cast<int>(p + a + dim)};
  for (int d : pc.actor_hidden_dims()) actor.push_back(d);
  actor.push_back(static_cast<int>(a));
  const std::string mean = g.Mlp(actor_in, "actor", actor, act);
  g.Op("Identity", {mean}, "", {}, kOnnxOutput);
}

}  // namespace

StatusOr<std::vector<std::pair<std::string, std::string>>> OnnxMetadata(
    const nn::Policy& policy, const config::RunConfig& cfg) {
  const nn::PolicyIo& io = policy.io();
  const config::ObservationConfig& oc = cfg.env().observation();
  if (oc.history_length() != io.history_length || 2 * oc.ref_half_window() + 1 != io.ref_tokens) {
    return InvalidArgumentError(
        "the run config's observation (env.observation.history_length " +
        std::to_string(oc.history_length()) + ", ref_half_window " +
        std::to_string(oc.ref_half_window()) + ") is not the policy's (history " +
        std::to_string(io.history_length) + ", " + std::to_string(io.ref_tokens) +
        " reference tokens): give the config the policy was trained with");
  }
  const config::ControlConfig& control = cfg.env().control();
  const env::PdGains gains = env::PdGains::FromConfig(control);
  const config::PolicyConfig& pc = policy.config();
  std::vector<std::pair<std::string, std::string>> m;
  m.emplace_back("rgmt_version", RGMT_VERSION);
  m.emplace_back("joint_names", Join(sim::kJointNames));
  m.emplace_back("default_joint_pos", Join(sim::kDefaultPose));
  m.emplace_back("action_scale", Join(gains.action_scale));
  m.emplace_back("joint_stiffness", Join(gains.kp));
  m.emplace_back("joint_damping", Join(gains.kd));
  m.emplace_back("effort_limit", Join(gains.effort));
  m.emplace_back("action_clip", Join(std::vector<double>{control.action_clip()}));
  m.emplace_back("action_target",
                 "q_target = q_ref(t) + action_scale * a, a = actions clipped to +-action_clip "
                 "when action_clip > 0 "
                 "(q_ref(t): the reference's joint angles at the current frame); "
                 "tau = clamp(Kp (q_target - q) - Kd qdot, +-effort_limit) at the physics rate");
  const double policy_dt = control.physics_dt_s() * control.decimation();
  m.emplace_back("policy_rate_hz", Join(std::vector<double>{1.0 / policy_dt}));
  m.emplace_back("physics_dt_s", Join(std::vector<double>{control.physics_dt_s()}));
  m.emplace_back("decimation", std::to_string(control.decimation()));
  m.emplace_back("obs_dim", std::to_string(io.obs_dim()));
  m.emplace_back("history_length", std::to_string(io.history_length));
  m.emplace_back("ref_tokens", std::to_string(io.ref_tokens));
  m.emplace_back("prop_dim", std::to_string(io.prop_dim));
  m.emplace_back("action_dim", std::to_string(io.action_dim));
  m.emplace_back("ref_dim", std::to_string(io.ref_dim));
  // name:offset:size, in the order of env/layout.h.
  m.emplace_back("observation_layout", "prop_history:" + std::to_string(io.o_hist_offset()) + ":" +
                                           std::to_string(io.history_length * io.prop_dim) +
                                           ",action_history:" + std::to_string(io.a_hist_offset()) +
                                           ":" + std::to_string(io.history_length * io.action_dim) +
                                           ",reference:" + std::to_string(io.ref_offset()) + ":" +
                                           std::to_string(io.ref_tokens * io.ref_dim));
  m.emplace_back("prop_layout",
                 "projected_gravity:0:3,base_ang_vel:3:3,joint_pos_rel:6:29,joint_vel:35:29");
  m.emplace_back("ref_token_layout",
                 "ref_lin_vel:0:3,ref_ang_vel:3:3,ref_gravity:6:3,ref_joint_pos:9:29");
  m.emplace_back(
      "observation_frames",
      "prop history oldest first (the last 64 are o_t, base frame, q - default_joint_pos); actions "
      "a_{t-H} .. a_{t-1} (raw policy outputs); reference tokens for frames t-L .. t+L clamped to "
      "the "
      "clip, each in its own reference root frame");
  m.emplace_back("body_names", Join(sim::kTrackedBodies));
  m.emplace_back("anchor_body_name", sim::kAnchorBody);
  m.emplace_back("use_fsq", pc.use_fsq() ? "true" : "false");
  m.emplace_back("fsq_levels", std::to_string(pc.fsq_levels()));
  m.emplace_back("empirical_normalization", policy.input_norm().dim() > 0 ? "true" : "false");
  m.emplace_back("config", config::ToText(cfg));
  return m;
}

StatusOr<std::string> PolicyToOnnx(const nn::Policy& policy, const config::RunConfig& cfg) {
  RGMT_ASSIGN_OR_RETURN(auto metadata, OnnxMetadata(policy, cfg));
  onnx::ModelProto model;
  model.set_ir_version(kOnnxIrVersion);
  model.set_producer_name("rgmt");
  model.set_producer_version(RGMT_VERSION);
  model.set_domain("org.rgmt");
  model.set_model_version(1);
  model.set_doc_string(
      "Extreme-RGMT tracking policy for the Unitree G1 (29 DoF): obs -> action mean");
  onnx::OperatorSetIdProto* opset = model.add_opset_import();
  opset->set_domain("");
  opset->set_version(kOnnxOpset);
  for (const auto& [key, value] : metadata) {
    onnx::StringStringEntryProto* e = model.add_metadata_props();
    e->set_key(key);
    e->set_value(value);
  }
  BuildGraph(policy, model.mutable_graph());
  std::string bytes;
  if (!model.SerializeToString(&bytes))
    return InternalError("ONNX export: the model did not serialize");
  return bytes;
}

Status ExportPolicyOnnx(const nn::Policy& policy, const config::RunConfig& cfg,
                        const std::string& path) {
  RGMT_ASSIGN_OR_RETURN(std::string bytes, PolicyToOnnx(policy, cfg));
  return WriteFileAtomic(path, bytes);
}

}  // namespace rgmt::exporter
