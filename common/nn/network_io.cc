#include "common/nn/network_io.h"

#include <google/protobuf/util/message_differencer.h>

#include <string>

namespace rgmt::nn {
namespace {

struct IoField {
  const char* key;
  int PolicyIo::*field;
};
constexpr IoField kIoFields[] = {{"io.history_length", &PolicyIo::history_length},
                                 {"io.ref_tokens", &PolicyIo::ref_tokens},
                                 {"io.prop_dim", &PolicyIo::prop_dim},
                                 {"io.action_dim", &PolicyIo::action_dim},
                                 {"io.ref_dim", &PolicyIo::ref_dim}};

WeightsBlock Block(const std::string& name, const ParamLayout& layout, const VecX<float>& data) {
  WeightsBlock block;
  block.name = name;
  block.tensors = layout.tensors();
  block.data = data;
  return block;
}

Status CheckConfig(const config::PolicyConfig& file_config, const config::PolicyConfig& want,
                   const std::string& source) {
  config::PolicyConfig got = file_config;
  ApplyPolicyDefaults(&got);
  google::protobuf::util::MessageDifferencer differ;
  differ.IgnoreField(config::PolicyConfig::descriptor()->FindFieldByName("init_noise_std"));
  std::string diff;
  differ.ReportDifferencesToString(&diff);
  if (!differ.Compare(got, want)) {
    while (!diff.empty() && diff.back() == '\n') diff.pop_back();
    for (char& c : diff) {
      if (c == '\n') c = ';';
    }
    return InvalidArgumentError(source +
                                ": made for another policy config (file -> this network): " + diff);
  }
  return OkStatus();
}

Status CheckBlock(const WeightsFile& file, const std::string& source, const std::string& name,
                  const ParamLayout& layout) {
  const WeightsBlock* block = file.FindBlock(name);
  if (block == nullptr) return InvalidArgumentError(source + ": no block \"" + name + "\"");
  if (block->data.size() != layout.size() || block->tensors.size() != layout.tensors().size()) {
    return InvalidArgumentError(
        source + ": block " + name + " has " + std::to_string(block->data.size()) +
        " parameters in " + std::to_string(block->tensors.size()) + " tensors, this network " +
        std::to_string(layout.size()) + " in " + std::to_string(layout.tensors().size()));
  }
  for (size_t i = 0; i < block->tensors.size(); ++i) {
    const TensorSpec& a = block->tensors[i];
    const TensorSpec& b = layout.tensors()[i];
    if (a.name != b.name || a.offset != b.offset || a.rows != b.rows || a.cols != b.cols) {
      return InvalidArgumentError(source + ": tensor " + std::to_string(i) + " of block " + name +
                                  " is " + a.name + " " + std::to_string(a.rows) + "x" +
                                  std::to_string(a.cols) + ", this network has " + b.name + " " +
                                  std::to_string(b.rows) + "x" + std::to_string(b.cols));
    }
  }
  return OkStatus();
}

StatusOr<PolicyIo> IoOf(const WeightsFile& file, const std::string& source) {
  PolicyIo io;
  for (const IoField& f : kIoFields) {
    const std::optional<int64_t> v = file.GetInt(f.key);
    if (!v) return InvalidArgumentError(source + ": no integer scalar " + f.key);
    // Generous for any robot, and small enough that PolicyIo's int sizes cannot overflow.
    constexpr int64_t kMaxIoSize = 16384;
    if (*v < 1 || *v > kMaxIoSize) {
      return InvalidArgumentError(source + ": " + f.key + " is " + std::to_string(*v) +
                                  ", outside 1.." + std::to_string(kMaxIoSize));
    }
    io.*f.field = static_cast<int>(*v);
  }
  return io;
}

}  // namespace

WeightsFile MakeWeightsFile(const Policy& actor, const Critic* critic) {
  WeightsFile file;
  file.config = actor.config();
  for (const IoField& f : kIoFields) file.SetInt(f.key, actor.io().*f.field);
  file.blocks.push_back(Block("actor", actor.layout(), actor.params()));
  if (critic != nullptr) {
    file.SetInt("critic.input_dim", critic->input_dim());
    file.blocks.push_back(Block("critic", critic->layout(), critic->params()));
  }
  return file;
}

void AddAdamState(const std::string& net, const Adam& adam, WeightsFile* file) {
  for (const auto& [suffix, data] :
       {std::pair<const char*, const Eigen::VectorXf*>(".adam.m", &adam.first_moment()),
        {".adam.v", &adam.second_moment()}}) {
    WeightsBlock block;
    block.name = net + suffix;
    block.data = *data;
    file->blocks.push_back(std::move(block));
  }
  file->SetInt(net + ".adam.step", adam.step());
  file->SetDouble(net + ".adam.learning_rate", adam.learning_rate());
}

Status LoadNetworks(const WeightsFile& file, const std::string& source, Policy* actor,
                    Critic* critic) {
  RGMT_RETURN_IF_ERROR(CheckConfig(file.config, actor->config(), source));
  RGMT_ASSIGN_OR_RETURN(const PolicyIo io, IoOf(file, source));
  for (const IoField& f : kIoFields) {
    if (io.*f.field != actor->io().*f.field) {
      return InvalidArgumentError(source + ": " + f.key + " is " + std::to_string(io.*f.field) +
                                  " in the file, " + std::to_string(actor->io().*f.field) +
                                  " in this network");
    }
  }
  RGMT_RETURN_IF_ERROR(CheckBlock(file, source, "actor", actor->layout()));
  if (critic != nullptr) {
    const std::optional<int64_t> input = file.GetInt("critic.input_dim");
    if (!input || *input != critic->input_dim()) {
      return InvalidArgumentError(source + ": critic.input_dim is " +
                                  (input ? std::to_string(*input) : std::string("missing")) +
                                  " in the file, " + std::to_string(critic->input_dim()) +
                                  " in this network");
    }
    RGMT_RETURN_IF_ERROR(CheckBlock(file, source, "critic", critic->layout()));
    critic->params() = file.FindBlock("critic")->data;
  }
  actor->params() = file.FindBlock("actor")->data;
  return OkStatus();
}

Status LoadAdamState(const WeightsFile& file, const std::string& source, const std::string& net,
                     Adam* adam) {
  const WeightsBlock* m = file.FindBlock(net + ".adam.m");
  const WeightsBlock* v = file.FindBlock(net + ".adam.v");
  const std::optional<int64_t> step = file.GetInt(net + ".adam.step");
  const std::optional<double> lr = file.GetDouble(net + ".adam.learning_rate");
  if (m == nullptr || v == nullptr || !step || !lr) {
    return InvalidArgumentError(source + ": no complete optimizer state for " + net);
  }
  RGMT_RETURN_IF_ERROR(adam->Restore(m->data, v->data, *step).WithPrefix(source));
  adam->set_learning_rate(*lr);
  return OkStatus();
}

Status SavePolicy(const std::string& path, const Policy& actor, const Critic* critic) {
  return WriteWeightsFile(path, MakeWeightsFile(actor, critic));
}

StatusOr<std::unique_ptr<Policy>> PolicyFromFile(const WeightsFile& file,
                                                 const std::string& source) {
  RGMT_ASSIGN_OR_RETURN(const PolicyIo io, IoOf(file, source));
  // The network the config and sizes describe must be the one the file holds, checked before
  // anything of its size is allocated (a damaged file could ask for gigabytes).
  StatusOr<Index> n = Policy::NumParamsOf(file.config, io);
  if (!n.ok()) return n.status().WithPrefix(source);
  const WeightsBlock* actor = file.FindBlock("actor");
  if (actor == nullptr) return InvalidArgumentError(source + ": no block 'actor'");
  if (actor->data.size() != *n) {
    return InvalidArgumentError(
        source + ": block 'actor' holds " + std::to_string(actor->data.size()) +
        " parameters; the file's config and sizes make a network of " + std::to_string(*n));
  }
  StatusOr<std::unique_ptr<Policy>> policy = Policy::Create(file.config, io, /*seed=*/0);
  if (!policy.ok()) return policy.status().WithPrefix(source);
  RGMT_RETURN_IF_ERROR(LoadNetworks(file, source, policy->get(), nullptr));
  return policy;
}

StatusOr<std::unique_ptr<Policy>> LoadPolicy(const std::string& path) {
  RGMT_ASSIGN_OR_RETURN(const WeightsFile file, ReadWeightsFile(path));
  return PolicyFromFile(file, path);
}

}  // namespace rgmt::nn
