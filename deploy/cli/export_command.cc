// `rgmt export`: a checkpoint's actor as an ONNX model (common/export/onnx_export.h).
#include <filesystem>
#include <iostream>

#include "common/config/config.h"
#include "common/export/onnx_export.h"
#include "common/nn/network_io.h"
#include "common/util/flags.h"
#include "deploy/cli/commands.h"

namespace rgmt::deploy {
int ExportMain(const std::vector<std::string>& args) {
  std::string checkpoint, onnx, config_path;
  std::vector<std::string> sets;
  FlagParser flags(
      "rgmt export --checkpoint CKPT --onnx OUT.onnx [--config FILE] [--set path=value]...",
      "Writes the checkpoint's actor (its deterministic forward: flat observation -> action\n"
      "mean, FSQ rounding included) as an ONNX model (opset 17) with the metadata a deploy\n"
      "stack needs as model properties: joint names, default pose, action scale, Kp / Kd,\n"
      "effort limits, observation layout, policy rate, the run config and rgmt's version\n"
      "(docs/export.md lists them). The control and observation figures come from the run\n"
      "config: --config, else RUN/config.textproto beside RUN/checkpoints/CKPT, else the\n"
      "embedded defaults. The file is written atomically.");
  flags.AddString("checkpoint", &checkpoint, "policy checkpoint or weights file (.rgmtw)", true);
  flags.AddString("onnx", &onnx, "output ONNX file", true);
  flags.AddString("config", &config_path,
                  "run config the policy was trained with (default: see above)");
  flags.AddRepeated("set", &sets, "override one config field");
  if (auto rc = ParseOrExit(flags, args, "export")) return *rc;
  if (config_path.empty()) config_path = RunConfigBesideCheckpoint(checkpoint);
  StatusOr<config::RunConfig> cfg = config::LoadRunConfig(config_path, sets);
  if (!cfg.ok()) {
    std::cerr << "rgmt export: " << cfg.status().message() << "\n";
    return kExitBadInput;
  }
  StatusOr<std::unique_ptr<nn::Policy>> policy = nn::LoadPolicy(checkpoint);
  if (!policy.ok()) {
    std::cerr << "rgmt export: " << policy.status().message() << "\n";
    return ExitCodeFor(policy.status());
  }
  if (Status s = exporter::ExportPolicyOnnx(**policy, *cfg, onnx); !s.ok()) {
    std::cerr << "rgmt export: " << checkpoint << ": " << s.message() << "\n";
    return ExitCodeFor(s);
  }
  std::error_code ec;
  std::cout << "wrote " << onnx << ": " << (*policy)->num_params()
            << " parameters, input obs [batch, " << (*policy)->obs_dim()
            << "], output actions [batch, " << (*policy)->action_dim() << "], opset "
            << exporter::kOnnxOpset << ", " << std::filesystem::file_size(onnx, ec)
            << " bytes (config: "
            << (config_path.empty() ? std::string("embedded defaults") : config_path) << ")\n";
  return kExitOk;
}

}  // namespace rgmt::deploy
