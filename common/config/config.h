// Loading, overriding and validating a run config (proto/config.proto, text format).
//   auto cfg = LoadRunConfig("deploy/configs/small.textproto", {"ppo.gamma=0.98"});
// Errors name where and what: "small.textproto:12: ppo.num_mini_batches (0) must be >= 1",
// "--set ppo.gama=1: no field 'gama' in ppo".
#ifndef RGMT_COMMON_CONFIG_CONFIG_H_
#define RGMT_COMMON_CONFIG_CONFIG_H_

#include <map>
#include <string>
#include <utility>
#include <vector>

#include <google/protobuf/message.h>

#include "common/util/status.h"
#include "proto/config.pb.h"

namespace rgmt::config {

// Where each field was last set: "file:line" or "--set"; keyed by path ("ppo.gamma",
// "policy.actor_hidden_dims[2]"). Fields left at their defaults are absent.
using FieldSources = std::map<std::string, std::string>;

// Parses `text` (named `filename` in messages) over the defaults, applies `overrides`
// ("a.b.c=value", in order), fills documented defaults of empty repeated fields, and
// validates. kInvalidArgument with every problem found, one per line.
StatusOr<RunConfig> ParseRunConfig(const std::string& text, const std::string& filename,
                                   const std::vector<std::string>& overrides = {});

// Several (text, filename) layers, each over the previous one: a field a later layer sets
// replaces the earlier value (a repeated field as a whole), so an experiment file can hold
// only what it changes. Then the overrides; errors name the layer a value came from.
StatusOr<RunConfig> ParseRunConfigLayers(
    const std::vector<std::pair<std::string, std::string>>& layers,
    const std::vector<std::string>& overrides = {});

// ParseRunConfig on the contents of `path`; an empty path means the embedded defaults.
// `path` may list several files separated by commas, applied in order (ParseRunConfigLayers):
//   LoadRunConfig("deploy/configs/small.textproto,deploy/configs/experiments/no_star.textproto")
StatusOr<RunConfig> LoadRunConfig(const std::string& path,
                                  const std::vector<std::string>& overrides = {});

// Applies one "a.b.c=value" override. Repeated fields take "[1, 2]" or "1,2" and are replaced.
Status ApplyOverride(const std::string& assignment, RunConfig* config, FieldSources* sources);

// Moves every set field that carries a (moved_to) option (a field's old place, kept so that
// older configs, run folders and --set lines still read) to its new place, and its source
// with it, warning once per field with where it was set. ParseRunConfigLayers runs it after
// the overrides. kInternal when an option names no field of the same type.
Status MigrateMovedFields(google::protobuf::Message* msg, const std::string& prefix,
                          FieldSources* sources);

// Fills empty repeated fields with their documented defaults (the paper's network sizes).
void ApplyDefaults(RunConfig* config);

// Checks every field against its (ge|gt|le|lt|nonempty) bounds and the cross-field rules;
// `sources` names where a bad value came from. Lists every problem, one per line.
Status ValidateRunConfig(const RunConfig& config, const FieldSources& sources = {},
                         const std::string& default_where = "config");

// The config as text format with every field printed, defaults included.
std::string ToText(const RunConfig& config);

}  // namespace rgmt::config

#endif  // RGMT_COMMON_CONFIG_CONFIG_H_
