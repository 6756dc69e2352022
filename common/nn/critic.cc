#include "common/nn/critic.h"

#include <algorithm>

#include "common/nn/gemm.h"
#include "common/nn/slot_parallel.h"

namespace rgmt::nn {
namespace {

std::vector<int> CriticDims(const config::PolicyConfig& config, Index input_dim) {
  RGMT_CHECK(input_dim >= 1 && config.critic_hidden_dims_size() >= 1)
      << "Critic: input_dim " << input_dim << ", " << config.critic_hidden_dims_size()
      << " hidden dims (apply the defaults first)";
  std::vector<int> dims = {static_cast<int>(input_dim)};
  for (int d : config.critic_hidden_dims()) dims.push_back(d);
  dims.push_back(1);
  return dims;
}

}  // namespace

template <typename S>
CriticT<S>::CriticT(const config::PolicyConfig& config, Index input_dim, uint64_t seed)
    : mlp_(CriticDims(config, input_dim), config.activation(), &layout_, "critic") {
  if (config.empirical_normalization())
    norm_ = InputNorm<S>(input_dim, &layout_, "critic_input_norm");
  params_ = VecX<S>::Zero(layout_.size());
  InitRng rng(seed);
  mlp_.Init(params_, &rng);
  if (norm_.dim() > 0) norm_.Init(params_);
}

template <typename S>
void CriticT<S>::Forward(const MatIn<S>& obs, Cache* cache, MatOut<S> value) const {
  RGMT_CHECK(obs.rows() == input_dim() && value.rows() == 1 && value.cols() == obs.cols())
      << "Critic::Forward: obs " << obs.rows() << "x" << obs.cols() << " (want " << input_dim()
      << " rows), value " << value.rows() << "x" << value.cols();
  cache->batch = obs.cols();
  auto x = cache->obs.Get(obs.rows(), obs.cols());
  x = obs;
  if (norm_.dim() > 0) norm_.Apply(params_, x);
  mlp_.Forward(params_, x, value, &cache->mlp);
}

template <typename S>
void CriticT<S>::Backward(const MatIn<S>& dvalue, Cache* cache, VecOut<S> grads) const {
  RGMT_CHECK(dvalue.rows() == 1 && dvalue.cols() == cache->batch && grads.size() == num_params())
      << "Critic::Backward: dvalue " << dvalue.rows() << "x" << dvalue.cols() << " (batch "
      << cache->batch << "), grads " << grads.size();
  mlp_.Backward(params_, cache->obs.View(input_dim(), cache->batch), dvalue, &cache->mlp,
                NoGrad<S>(), grads);
}

template <typename S>
void CriticT<S>::ReserveTraining(Index batch, Cache* cache) const {
  Index width = 1;
  for (const Linear<S>& l : mlp_.layers()) width = std::max({width, l.in(), l.out()});
  ThreadGemmScratch<S>().Reserve(width, std::max(width, batch));
  const MatX<S> zeros = MatX<S>::Zero(input_dim(), batch);
  MatX<S> value(1, batch);
  Forward(zeros, cache, value);
  VecX<S> grads = VecX<S>::Zero(num_params());
  Backward(MatX<S>::Zero(1, batch), cache, grads);
}

template <typename S>
void CriticT<S>::ForwardParallel(const MatIn<S>& obs, MatOut<S> value,
                                 const ParallelOptions& options, Workspace* ws) const {
  RGMT_CHECK(value.cols() == obs.cols()) << "value cols " << value.cols() << " vs " << obs.cols();
  ws->caches.resize(ResolveThreads(options));
  ForEachChunk(
      obs.cols(), WithConstantWeights(options, params_), [&](int t, Index begin, Index count) {
        Forward(obs.middleCols(begin, count), &ws->caches[t], value.middleCols(begin, count));
      });
}

template <typename S>
double CriticT<S>::ForwardBackward(const MatIn<S>& obs, const LossFn& loss, VecOut<S> grads,
                                   const ParallelOptions& options, Workspace* ws) const {
  RGMT_CHECK(grads.size() == num_params()) << "grads " << grads.size();
  const int threads = ResolveThreads(options);
  ws->caches.resize(threads);
  ws->value.resize(threads);
  ws->dvalue.resize(threads);
  return SlotParallelGradient<S>(
      obs.cols(), num_params(), WithConstantWeights(options, params_), &ws->slot_grads, grads,
      [&](int t, Index begin, Index count, VecOut<S> slot_grad) {
        auto value = ws->value[t].Get(1, count);
        Forward(obs.middleCols(begin, count), &ws->caches[t], value);
        auto dvalue = ws->dvalue[t].Get(1, count);
        dvalue.setZero();
        const double l = loss(begin, Eigen::Map<const VecX<S>>(value.data(), count),
                              Eigen::Map<VecX<S>>(dvalue.data(), count));
        Backward(dvalue, &ws->caches[t], slot_grad);
        return l;
      });
}

template <typename S>
double CriticT<S>::TrainMacsPerSample() const {
  return 3 * mlp_.ForwardMacs(1) - mlp_.layers().front().ForwardMacs(1);
}

template class CriticT<float>;
template class CriticT<double>;

}  // namespace rgmt::nn
