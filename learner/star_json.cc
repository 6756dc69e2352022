#include "learner/star_json.h"

#include <charconv>
#include <cmath>
#include <cstdint>
#include <string_view>
#include <vector>

namespace rgmt::learner {
namespace {

// A minimal streaming JSON writer: it places the commas and colons. Keys are literals.
class JsonWriter {
 public:
  void BeginObject() { Open('{'); }
  void EndObject() { Close('}'); }
  void BeginArray() { Open('['); }
  void EndArray() { Close(']'); }
  void Key(std::string_view key) {
    Separate();
    out_ += '"';
    out_ += key;
    out_ += "\":";
    after_key_ = true;
  }
  void Int(int64_t v) {
    Separate();
    char buf[24];
    const auto r = std::to_chars(buf, buf + sizeof(buf), v);
    out_.append(buf, r.ptr);
  }
  void Double(double v) {
    Separate();
    if (!std::isfinite(v)) {
      out_ += "null";
      return;
    }
    char buf[32];
    const auto r = std::to_chars(buf, buf + sizeof(buf), v);
    out_.append(buf, r.ptr);
  }
  void Bool(bool v) {
    Separate();
    out_ += v ? "true" : "false";
  }
  void String(std::string_view s) {  // only ever given plain ASCII literals
    Separate();
    out_ += '"';
    out_ += s;
    out_ += '"';
  }
  template <typename T>
  void IntArray(std::string_view key, const std::vector<T>& values) {
    Key(key);
    BeginArray();
    for (const T& v : values) Int(static_cast<int64_t>(v));
    EndArray();
  }
  template <typename T>
  void DoubleArray(std::string_view key, const std::vector<T>& values) {
    Key(key);
    BeginArray();
    for (const T& v : values) Double(static_cast<double>(v));
    EndArray();
  }
  std::string Take() { return std::move(out_); }

 private:
  void Separate() {
    if (after_key_) {
      after_key_ = false;
      return;
    }
    if (!first_.empty()) {
      if (!first_.back()) out_ += ',';
      first_.back() = false;
    }
  }
  void Open(char c) {
    Separate();
    out_ += c;
    first_.push_back(true);
  }
  void Close(char c) {
    first_.pop_back();
    out_ += c;
  }

  std::string out_;
  std::vector<bool> first_;  // per open container: nothing written in it yet
  bool after_key_ = false;
};

void WriteMoments(JsonWriter& w, std::string_view key, const MomentStats& m) {
  w.Key(key);
  w.BeginObject();
  w.Key("count");
  w.Int(m.count);
  w.Key("mean");
  w.Double(m.mean);
  w.Key("std");
  w.Double(m.std);
  w.EndObject();
}

void WriteTransitions(JsonWriter& w, const StarPlan& plan) {
  std::vector<int32_t> env;
  std::vector<int32_t> step;
  for (int32_t i : plan.transitions) {
    env.push_back(i % plan.num_envs);
    step.push_back(i / plan.num_envs);
  }
  w.Key("transitions");
  w.BeginObject();
  w.IntArray("index", plan.transitions);
  w.IntArray("env", env);
  w.IntArray("step", step);
  w.IntArray("bin", plan.bins);
  w.DoubleArray("w", plan.weights);
  w.DoubleArray("raw_advantage", plan.raw_advantages);
  w.Key("group");
  w.BeginArray();
  for (uint8_t h : plan.high) w.String(h ? "H" : "E");
  w.EndArray();
  w.DoubleArray("normalized_advantage", plan.normalized_advantages);
  w.IntArray("fragment", plan.fragment_of);
  w.EndObject();
}

void WriteFragments(JsonWriter& w, const StarPlan& plan) {
  w.Key("fragments");
  w.BeginArray();
  for (size_t id = 0; id < plan.fragments.size(); ++id) {
    const Fragment& f = plan.fragments[id];
    w.BeginObject();
    w.Key("id");
    w.Int(static_cast<int64_t>(id));
    w.Key("env");
    w.Int(f.env);
    w.Key("first_step");
    w.Int(f.first_step);
    w.Key("last_step");
    w.Int(f.last_step);
    w.Key("length");
    w.Int(f.last_step - f.first_step + 1);
    w.Key("ends_episode");
    w.Bool(f.ends_episode);
    w.Key("eta");
    w.Double(f.eta);
    w.Key("kept");
    w.Bool(f.kept);
    w.Key("scores");
    w.BeginArray();
    for (const BinScore& s : f.scores) {
      w.BeginObject();
      w.Key("bin");
      w.Int(s.bin);
      w.Key("q");
      w.Double(s.q);
      w.Key("count");
      w.Int(s.count);
      w.Key("rank");
      w.Int(s.rank);
      w.Key("kept");
      w.Bool(s.kept);
      w.EndObject();
    }
    w.EndArray();
    w.EndObject();
  }
  w.EndArray();
}

void WriteSelections(JsonWriter& w, const StarPlan& plan) {
  w.Key("bins");
  w.BeginArray();
  for (const BinSelection& s : plan.selections) {
    w.BeginObject();
    w.Key("bin");
    w.Int(s.bin);
    w.Key("num_pairs");
    w.Int(s.num_pairs);
    w.Key("k");
    w.Int(s.k);
    w.IntArray("kept_fragments", s.kept_fragments);
    w.EndObject();
  }
  w.EndArray();
}

void WriteMiniBatches(JsonWriter& w, std::span<const MiniBatch> mini_batches) {
  w.Key("mini_batches");
  w.BeginArray();
  for (const MiniBatch& mb : mini_batches) {
    w.BeginObject();
    w.Key("epoch");
    w.Int(mb.epoch);
    w.Key("index");
    w.Int(mb.index);
    w.Key("size");
    w.Int(static_cast<int64_t>(mb.indices.size()));
    w.Key("num_from_pool");
    w.Int(mb.num_from_pool());
    w.IntArray("indices", mb.indices);
    w.Key("from_pool");
    w.BeginArray();
    for (uint8_t p : mb.from_pool) w.Bool(p != 0);
    w.EndArray();
    w.EndObject();
  }
  w.EndArray();
}

}  // namespace

std::string StarPlanToJson(const StarPlan& plan, std::span<const MiniBatch> mini_batches) {
  JsonWriter w;
  w.BeginObject();
  w.Key("num_envs");
  w.Int(plan.num_envs);
  w.Key("horizon");
  w.Int(plan.horizon);
  w.Key("options");
  w.BeginObject();
  w.Key("rho_topk");
  w.Double(plan.options.rho_topk);
  w.Key("rho_star");
  w.Double(plan.options.rho_star);
  w.Key("advantage_eps");
  w.Double(plan.options.advantage_eps);
  w.Key("weight_tolerance");
  w.Double(plan.options.weight_tolerance);
  w.EndObject();
  w.Key("groups");
  w.BeginObject();
  WriteMoments(w, "high", plan.high_stats);
  WriteMoments(w, "easy", plan.easy_stats);
  w.EndObject();
  WriteTransitions(w, plan);
  WriteFragments(w, plan);
  WriteSelections(w, plan);
  w.Key("pool");
  w.BeginObject();
  w.Key("size");
  w.Int(static_cast<int64_t>(plan.pool.size()));
  w.IntArray("indices", plan.pool);
  w.DoubleArray("weights", plan.pool_weights);
  w.EndObject();
  WriteMiniBatches(w, mini_batches);
  w.EndObject();
  return w.Take();
}

}  // namespace rgmt::learner
