#include "learner/star.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <string>
#include <utility>

namespace rgmt::learner {
namespace {

template <typename T>
void CheckSize(std::span<T> s, size_t n, const char* name) {
  RGMT_CHECK(s.size() == n) << name << " has " << s.size() << " entries, want " << n;
}

// Splits D into fragments (see star.h); fills plan->fragment_of and plan->fragments.
void BuildFragments(const StarInputs& in, const std::vector<int32_t>& position_in_d,
                    StarPlan* plan) {
  const auto e_count = static_cast<size_t>(in.num_envs);
  plan->fragment_of.assign(plan->transitions.size(), -1);
  for (int env = 0; env < in.num_envs; ++env) {
    int32_t open = -1;
    for (int t = 0; t < in.horizon; ++t) {
      const size_t i = static_cast<size_t>(t) * e_count + static_cast<size_t>(env);
      const int32_t pos = position_in_d[i];
      if (pos < 0) {
        open = -1;
        continue;
      }
      if (open < 0) {
        open = static_cast<int32_t>(plan->fragments.size());
        Fragment f;
        f.env = env;
        f.first_step = t;
        plan->fragments.push_back(std::move(f));
      }
      Fragment& f = plan->fragments[static_cast<size_t>(open)];
      f.last_step = t;
      plan->fragment_of[static_cast<size_t>(pos)] = open;
      if (in.failure[i] != 0 || in.timeout[i] != 0 || in.diverged[i] != 0) {
        f.ends_episode = true;
        open = -1;
      }
    }
  }
}

// Scores every (bin, fragment) pair of H and keeps the top k_b per bin.
void ScoreAndSelect(StarPlan* plan) {
  struct Sum {
    double sum = 0.0;
    int32_t count = 0;
  };
  std::map<std::pair<int32_t, int32_t>, Sum> pairs;  // (bin, fragment), ordered
  for (size_t k = 0; k < plan->transitions.size(); ++k) {
    if (!plan->high[k]) continue;
    Sum& s = pairs[{plan->bins[k], plan->fragment_of[k]}];
    s.sum += plan->raw_advantages[k];
    ++s.count;
  }
  auto it = pairs.begin();
  while (it != pairs.end()) {
    const int32_t bin = it->first.first;
    std::vector<BinScore> ranked;
    std::vector<int32_t> frag_ids;
    std::vector<size_t> order;
    for (; it != pairs.end() && it->first.first == bin; ++it) {
      ranked.push_back(
          BinScore{.bin = bin, .q = it->second.sum / it->second.count, .count = it->second.count});
      frag_ids.push_back(it->first.second);
      order.push_back(order.size());
    }
    // frag_ids ascend, so a stable sort on q descending breaks ties by fragment id
    std::stable_sort(order.begin(), order.end(),
                     [&](size_t a, size_t b) { return ranked[a].q > ranked[b].q; });
    BinSelection sel;
    sel.bin = bin;
    sel.num_pairs = static_cast<int32_t>(ranked.size());
    const double want = std::ceil(plan->options.rho_topk * sel.num_pairs - 1e-9);
    sel.k = std::min(sel.num_pairs, std::max(static_cast<int32_t>(want), 1));
    for (size_t r = 0; r < order.size(); ++r) {
      BinScore& s = ranked[order[r]];
      s.rank = static_cast<int32_t>(r);
      s.kept = static_cast<int32_t>(r) < sel.k;
      if (s.kept) sel.kept_fragments.push_back(frag_ids[order[r]]);
    }
    for (size_t p = 0; p < ranked.size(); ++p) {
      Fragment& f = plan->fragments[static_cast<size_t>(frag_ids[p])];
      f.kept = f.kept || ranked[p].kept;
      f.scores.push_back(ranked[p]);
    }
    plan->selections.push_back(std::move(sel));
  }
}

// eta per fragment, then P and omega.
void BuildPool(StarPlan* plan) {
  std::vector<double> w_sum(plan->fragments.size(), 0.0);
  std::vector<int32_t> w_count(plan->fragments.size(), 0);
  for (size_t k = 0; k < plan->transitions.size(); ++k) {
    const auto f = static_cast<size_t>(plan->fragment_of[k]);
    w_sum[f] += plan->weights[k];
    ++w_count[f];
  }
  for (size_t f = 0; f < plan->fragments.size(); ++f) {
    plan->fragments[f].eta = w_count[f] > 0 ? w_sum[f] / w_count[f] : 0.0;
  }
  double total = 0.0;
  for (size_t k = 0; k < plan->transitions.size(); ++k) {
    const Fragment& f = plan->fragments[static_cast<size_t>(plan->fragment_of[k])];
    if (!f.kept) continue;
    plan->pool.push_back(plan->transitions[k]);
    plan->pool_weights.push_back(f.eta);
    total += f.eta;
  }
  if (plan->pool.empty()) return;
  if (total > 0.0) {
    for (double& w : plan->pool_weights) w /= total;
  } else {
    // every w of the pool is 0 (cannot happen with H non-empty); fall back to uniform
    std::fill(plan->pool_weights.begin(), plan->pool_weights.end(),
              1.0 / static_cast<double>(plan->pool.size()));
  }
}

}  // namespace

StarOptions StarOptions::FromConfig(const config::StarConfig& star) {
  StarOptions o;
  o.rho_topk = star.rho_topk();
  o.rho_star = star.rho_star();
  o.advantage_eps = star.advantage_eps();
  return o;
}

Status StarOptions::Validate() const {
  if (!(rho_topk > 0.0 && rho_topk <= 1.0)) {
    return InvalidArgumentError("star: rho_topk (" + std::to_string(rho_topk) +
                                ") must be in (0, 1]");
  }
  if (!(rho_star >= 0.0 && rho_star <= 1.0)) {
    return InvalidArgumentError("star: rho_star (" + std::to_string(rho_star) +
                                ") must be in [0, 1]");
  }
  if (!(advantage_eps > 0.0)) {
    return InvalidArgumentError("star: advantage_eps (" + std::to_string(advantage_eps) +
                                ") must be > 0");
  }
  if (!(weight_tolerance >= 0.0)) {
    return InvalidArgumentError("star: weight_tolerance (" + std::to_string(weight_tolerance) +
                                ") must be >= 0");
  }
  return OkStatus();
}

StarInputs StarInputsFrom(const RolloutStorage& storage, std::span<const float> weights) {
  return StarInputs{.num_envs = storage.num_envs(),
                    .horizon = storage.horizon(),
                    .roles = storage.roles(),
                    .failure = storage.failure(),
                    .timeout = storage.timeout(),
                    .diverged = storage.diverged(),
                    .bins = storage.bins(),
                    .weights = weights,
                    .raw_advantages = storage.advantages()};
}

void DifficultyWeights(std::span<const int32_t> bins, std::span<const double> bin_probs,
                       int num_bins, std::span<float> weights) {
  CheckSize(weights, bins.size(), "weights");
  RGMT_CHECK(num_bins >= 1) << "num_bins " << num_bins << " must be >= 1";
  for (size_t i = 0; i < bins.size(); ++i) {
    RGMT_CHECK(bins[i] >= 0 && static_cast<size_t>(bins[i]) < bin_probs.size())
        << "bin " << bins[i] << " of transition " << i << " outside [0, " << bin_probs.size()
        << ")";
    weights[i] = static_cast<float>(num_bins * bin_probs[static_cast<size_t>(bins[i])]);
  }
}

StarPlan PlanStar(const StarInputs& in, const StarOptions& options,
                  std::span<float> normalized_out) {
  RGMT_CHECK(in.num_envs >= 1 && in.horizon >= 1)
      << "num_envs " << in.num_envs << ", horizon " << in.horizon << " must be >= 1";
  const size_t n = static_cast<size_t>(in.num_envs) * static_cast<size_t>(in.horizon);
  CheckSize(in.roles, n, "roles");
  CheckSize(in.failure, n, "failure");
  CheckSize(in.timeout, n, "timeout");
  CheckSize(in.diverged, n, "diverged");
  CheckSize(in.bins, n, "bins");
  CheckSize(in.weights, n, "weights");
  CheckSize(in.raw_advantages, n, "raw_advantages");
  if (!normalized_out.empty()) CheckSize(normalized_out, n, "normalized_out");

  StarPlan plan;
  plan.num_envs = in.num_envs;
  plan.horizon = in.horizon;
  plan.options = options;
  std::vector<int32_t> position_in_d(n, -1);
  for (size_t i = 0; i < n; ++i) {
    if (in.roles[i] != static_cast<uint8_t>(Role::kAcquisition)) continue;
    position_in_d[i] = static_cast<int32_t>(plan.transitions.size());
    plan.transitions.push_back(static_cast<int32_t>(i));
    plan.bins.push_back(in.bins[i]);
    plan.weights.push_back(in.weights[i]);
    plan.raw_advantages.push_back(in.raw_advantages[i]);
    plan.high.push_back(in.weights[i] > 1.0 + options.weight_tolerance ? 1 : 0);
  }

  // (a) normalise H and E apart
  plan.normalized_advantages.assign(plan.transitions.size(), 0.0f);
  plan.high_stats = NormalizeAdvantages(plan.raw_advantages, plan.high, 1, options.advantage_eps,
                                        plan.normalized_advantages);
  plan.easy_stats = NormalizeAdvantages(plan.raw_advantages, plan.high, 0, options.advantage_eps,
                                        plan.normalized_advantages);
  if (!normalized_out.empty()) {
    for (size_t k = 0; k < plan.transitions.size(); ++k) {
      normalized_out[static_cast<size_t>(plan.transitions[k])] = plan.normalized_advantages[k];
    }
  }
  // (b) fragments, (c) scores and top-k, (d) pool and omega
  BuildFragments(in, position_in_d, &plan);
  ScoreAndSelect(&plan);
  BuildPool(&plan);
  return plan;
}

StarMiniBatchSampler::StarMiniBatchSampler(const StarPlan& plan, int num_mini_batches)
    : plan_(plan),
      num_mini_batches_(num_mini_batches),
      stream_(plan.transitions),
      cursor_(plan.transitions.size()) {
  RGMT_CHECK(num_mini_batches >= 1) << "num_mini_batches " << num_mini_batches << " must be >= 1";
  sizes_ = ChunkSizes(static_cast<int64_t>(plan.transitions.size()), num_mini_batches);
  pool_draws_.assign(sizes_.size(), 0);
  if (!plan.pool.empty()) {
    for (size_t k = 0; k < sizes_.size(); ++k) {
      const int32_t m = sizes_[k];
      const auto floor_star = static_cast<int32_t>(std::floor(plan.options.rho_star * m));
      pool_draws_[k] = std::min(m, std::max(floor_star, 1));
    }
  }
  double running = 0.0;
  for (double w : plan.pool_weights) {
    running += w;
    cumulative_.push_back(running);
  }
}

void StarMiniBatchSampler::NextEpoch(int epoch, std::mt19937_64& rng, std::vector<MiniBatch>* out) {
  RGMT_CHECK(out != nullptr) << "out is null";
  if (plan_.pool.empty()) {
    PartitionMiniBatches(plan_.transitions, num_mini_batches_, epoch, rng, out);
    return;
  }
  for (int k = 0; k < num_mini_batches_; ++k) {
    MiniBatch mb;
    mb.epoch = epoch;
    mb.index = k;
    const auto from_pool = static_cast<size_t>(pool_draws_[static_cast<size_t>(k)]);
    const auto from_d = static_cast<size_t>(sizes_[static_cast<size_t>(k)]) - from_pool;
    TakeFromStream(from_d, rng, &mb.indices);
    for (size_t j = 0; j < from_pool; ++j) mb.indices.push_back(DrawFromPool(rng));
    mb.from_pool.assign(from_d, 0);
    mb.from_pool.resize(from_d + from_pool, 1);
    out->push_back(std::move(mb));
  }
}

void StarMiniBatchSampler::TakeFromStream(size_t count, std::mt19937_64& rng,
                                          std::vector<int32_t>* out) {
  RGMT_CHECK(count == 0 || !stream_.empty()) << count << " draws from an empty D";
  while (count > 0) {
    if (cursor_ == stream_.size()) {
      Shuffle(stream_, rng);
      cursor_ = 0;
    }
    const size_t take = std::min(count, stream_.size() - cursor_);
    out->insert(out->end(), stream_.begin() + static_cast<std::ptrdiff_t>(cursor_),
                stream_.begin() + static_cast<std::ptrdiff_t>(cursor_ + take));
    cursor_ += take;
    count -= take;
  }
}

int32_t StarMiniBatchSampler::DrawFromPool(std::mt19937_64& rng) const {
  const double u = UniformUnit(rng) * cumulative_.back();
  auto it = std::upper_bound(cumulative_.begin(), cumulative_.end(), u);
  if (it == cumulative_.end()) --it;
  return plan_.pool[static_cast<size_t>(it - cumulative_.begin())];
}

}  // namespace rgmt::learner
