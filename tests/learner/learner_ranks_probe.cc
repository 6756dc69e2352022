// learner_ranks_probe OUT THREADS CHUNK: three Full-variant updates of a tiny learner (with
// pi_ref, STAR and L_con) on fixed synthetic rollouts, by one process or, under mpirun, by
// rank 0 with the others following (learner/learner_ranks.h). Rank 0 writes OUT: the final
// checkpoint's bytes, then every update's statistics as hex floats. learner_ranks_test
// compares the files of runs with different rank and thread counts.
#include <cinttypes>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <string>

#include "common/nn/weights_io.h"
#include "common/util/files.h"
#include "learner/learner_ranks.h"
#include "tests/learner/tiny_learner.h"

int main(int argc, char** argv) {
  using namespace rgmt;
  using namespace rgmt::learner;
  std::unique_ptr<LearnerRanks> ranks;
  if (LearnerRanks::Launched()) {
    auto r = LearnerRanks::Init(&argc, &argv);
    if (!r.ok()) {
      std::fprintf(stderr, "probe: %s\n", r.status().message().c_str());
      return 2;
    }
    ranks = std::move(*r);
    if (ranks->rank() > 0) {
      const Status s = ranks->Follow();
      if (!s.ok()) std::fprintf(stderr, "probe: %s\n", s.message().c_str());
      return s.ok() ? 0 : 1;
    }
  }
  if (argc != 4) {
    std::fprintf(stderr, "usage: learner_ranks_probe OUT THREADS CHUNK\n");
    return 2;
  }
  const std::string out = argv[1];
  auto base = tiny::MakeLearner(config::STAGE1);
  LearnerOptions o = tiny::TinyOptions(config::FULL);
  o.config.mutable_runtime()->set_threads(std::atoi(argv[2]));
  o.config.mutable_runtime()->set_learner_chunk_size(std::atoi(argv[3]));
  o.group = ranks && ranks->size() > 1 ? ranks.get() : nullptr;
  auto made = PpoLearner::Create(o);
  if (!made.ok()) return 1;
  PpoLearner& l = **made;
  if (!l.InitFromBase(base->Checkpoint(), "base").ok()) return 1;
  if (o.group != nullptr) ranks->SendInit(o, l);
  std::string stats;
  Eigen::MatrixXf last;
  for (uint64_t k = 0; k < 3; ++k) {
    tiny::FillRollout(&l, 20 + k, &last);
    if (o.group != nullptr) ranks->SendUpdate(l, last, tiny::kProbs);
    const UpdateStats st = l.Update(last, tiny::kProbs);
    char line[512];
    std::snprintf(line, sizeof(line),
                  "update %" PRId64
                  " policy %a value %a entropy %a kl %a lr %a clip %a gnorm %a lcon %a lambda %a\n",
                  st.update, st.policy_loss, st.value_loss, st.entropy, st.kl, st.learning_rate,
                  st.clip_fraction, st.grad_norm, st.l_con, st.lambda_con);
    stats += line;
  }
  if (ranks) ranks->SendStop();
  const Status w = WriteFileAtomic(out, nn::EncodeWeights(l.Checkpoint()) + "\n" + stats);
  if (!w.ok()) {
    std::fprintf(stderr, "probe: %s\n", w.message().c_str());
    return 1;
  }
  std::printf("%s", stats.c_str());
  return 0;
}
