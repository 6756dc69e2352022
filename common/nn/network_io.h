// Networks and optimizer state to and from weights files (weights_io.h). A file holds
//   block "actor"  (the actor's flat parameters and tensor table), scalars io.history_length,
//                  io.ref_tokens, io.prop_dim, io.action_dim, io.ref_dim;
//   block "critic" (optional) and scalar critic.input_dim;
//   checkpoints add "<net>.adam.m", "<net>.adam.v", "<net>.adam.step",
//   "<net>.adam.learning_rate" and whatever counters the learner sets.
#ifndef RGMT_COMMON_NN_NETWORK_IO_H_
#define RGMT_COMMON_NN_NETWORK_IO_H_

#include <memory>
#include <string>

#include "common/nn/adam.h"
#include "common/nn/critic.h"
#include "common/nn/policy.h"
#include "common/nn/weights_io.h"
#include "common/util/status.h"

namespace rgmt::nn {

// A file holding the actor and, if not null, the critic.
WeightsFile MakeWeightsFile(const Policy& actor, const Critic* critic);
// Adds `adam`'s moments and step to `file` under "<net>.adam.*".
void AddAdamState(const std::string& net, const Adam& adam, WeightsFile* file);

// Copies the file's parameters into `actor` and (if not null) `critic` after checking that
// the file was made for the same config (init_noise_std aside), observation sizes, critic
// input size and tensor table; kInvalidArgument naming the difference otherwise. `source`
// names the file in messages. Nothing is changed on error.
Status LoadNetworks(const WeightsFile& file, const std::string& source, Policy* actor,
                    Critic* critic);
// Restores `adam` (moments, step, learning rate) from "<net>.adam.*".
Status LoadAdamState(const WeightsFile& file, const std::string& source, const std::string& net,
                     Adam* adam);

// Writes MakeWeightsFile(actor, critic) to `path` atomically.
Status SavePolicy(const std::string& path, const Policy& actor, const Critic* critic);
// Builds the actor a file describes (its config and observation sizes) with its weights.
StatusOr<std::unique_ptr<Policy>> LoadPolicy(const std::string& path);
// The same from a decoded file; `source` names it in messages.
StatusOr<std::unique_ptr<Policy>> PolicyFromFile(const WeightsFile& file,
                                                 const std::string& source);

}  // namespace rgmt::nn

#endif  // RGMT_COMMON_NN_NETWORK_IO_H_
