#include "learner/star_json.h"

#include <gtest/gtest.h>

#include <cctype>
#include <cstdlib>
#include <limits>
#include <map>
#include <memory>
#include <string>
#include <vector>

namespace rgmt::learner {
namespace {

// A strict little JSON reader for the test: a syntax error fails the parse.
struct Json {
  enum Kind { kNull, kBool, kNumber, kString, kArray, kObject } kind = kNull;
  bool boolean = false;
  double number = 0.0;
  std::string string;
  std::vector<Json> array;
  std::map<std::string, Json> object;

  const Json& operator[](const std::string& key) const {
    static const Json missing;
    auto it = object.find(key);
    EXPECT_NE(it, object.end()) << "no key " << key;
    return it == object.end() ? missing : it->second;
  }
  const Json& operator[](size_t i) const { return array.at(i); }
};

class Reader {
 public:
  explicit Reader(const std::string& text) : s_(text) {}
  bool Parse(Json* out) {
    if (!Value(out)) return false;
    Space();
    return pos_ == s_.size();
  }

 private:
  void Space() {
    while (pos_ < s_.size() && std::isspace(static_cast<unsigned char>(s_[pos_]))) ++pos_;
  }
  bool Eat(char c) {
    Space();
    if (pos_ < s_.size() && s_[pos_] == c) {
      ++pos_;
      return true;
    }
    return false;
  }
  bool Word(const char* w) {
    const std::string word(w);
    if (s_.compare(pos_, word.size(), word) != 0) return false;
    pos_ += word.size();
    return true;
  }
  bool String(std::string* out) {
    if (!Eat('"')) return false;
    while (pos_ < s_.size() && s_[pos_] != '"') {
      if (s_[pos_] == '\\') return false;  // the writer never escapes
      out->push_back(s_[pos_++]);
    }
    return Eat('"');
  }
  bool Value(Json* v) {
    Space();
    if (pos_ >= s_.size()) return false;
    const char c = s_[pos_];
    if (c == '{') {
      ++pos_;
      v->kind = Json::kObject;
      if (Eat('}')) return true;
      do {
        std::string key;
        if (!String(&key) || !Eat(':') || v->object.count(key)) return false;
        if (!Value(&v->object[key])) return false;
      } while (Eat(','));
      return Eat('}');
    }
    if (c == '[') {
      ++pos_;
      v->kind = Json::kArray;
      if (Eat(']')) return true;
      do {
        v->array.emplace_back();
        if (!Value(&v->array.back())) return false;
      } while (Eat(','));
      return Eat(']');
    }
    if (c == '"') {
      v->kind = Json::kString;
      return String(&v->string);
    }
    if (Word("true") || Word("false")) {
      v->kind = Json::kBool;
      v->boolean = s_[pos_ - 1] == 'e' && s_[pos_ - 2] == 'u';  // "true" ends in "ue"
      return true;
    }
    if (Word("null")) return true;
    char* end = nullptr;
    v->kind = Json::kNumber;
    v->number = std::strtod(s_.c_str() + pos_, &end);
    if (end == s_.c_str() + pos_) return false;
    pos_ = static_cast<size_t>(end - s_.c_str());
    return true;
  }

  const std::string& s_;
  size_t pos_ = 0;
};

TEST(StarJsonTest, ReaderRejectsBrokenJson) {
  auto parses = [](const std::string& text) {
    Json v;
    return Reader(text).Parse(&v);
  };
  EXPECT_FALSE(parses("{\"a\":1"));
  EXPECT_FALSE(parses("{\"a\":1,}"));
  EXPECT_FALSE(parses("[1 2]"));
  EXPECT_FALSE(parses("{\"a\":1,\"a\":2}"));
  EXPECT_TRUE(parses("{\"a\":[1,true,null,\"x\"]}"));
}

// The 2-env x 4-step buffer: env 0 in bin 0 (w 1.5), fails at t = 1; env 1 in bin 1 (w 0.5).
StarPlan SmallPlan() {
  static const std::vector<uint8_t> roles(8, static_cast<uint8_t>(Role::kAcquisition));
  static const std::vector<uint8_t> failure = {0, 0, 1, 0, 0, 0, 0, 0};
  static const std::vector<uint8_t> zeros(8, 0);
  static const std::vector<int32_t> bins = {0, 1, 0, 1, 0, 1, 0, 1};
  static const std::vector<float> w = {1.5f, 0.5f, 1.5f, 0.5f, 1.5f, 0.5f, 1.5f, 0.5f};
  static const std::vector<float> adv = {1, 0, 2, 0, 5, 0, 7, 0};
  return PlanStar(StarInputs{.num_envs = 2,
                             .horizon = 4,
                             .roles = roles,
                             .failure = failure,
                             .timeout = zeros,
                             .diverged = zeros,
                             .bins = bins,
                             .weights = w,
                             .raw_advantages = adv},
                  StarOptions{});
}

TEST(StarJsonTest, ExplanationParsesBackWithItsValues) {
  const StarPlan plan = SmallPlan();
  StarMiniBatchSampler sampler(plan, 2);
  std::mt19937_64 rng(9);
  std::vector<MiniBatch> batches;
  sampler.NextEpoch(0, rng, &batches);
  const std::string text = StarPlanToJson(plan, batches);
  Json j;
  ASSERT_TRUE(Reader(text).Parse(&j)) << text;
  EXPECT_EQ(j["num_envs"].number, 2);
  EXPECT_EQ(j["horizon"].number, 4);
  EXPECT_DOUBLE_EQ(j["options"]["rho_star"].number, 0.25);
  // H = env 0: 1 2 5 7, mean 3.75; E = env 1: all 0.
  EXPECT_EQ(j["groups"]["high"]["count"].number, 4);
  EXPECT_DOUBLE_EQ(j["groups"]["high"]["mean"].number, 3.75);
  EXPECT_EQ(j["groups"]["easy"]["std"].number, 0);
  const Json& t = j["transitions"];
  ASSERT_EQ(t["index"].array.size(), 8u);
  EXPECT_EQ(t["group"][0].string, "H");
  EXPECT_EQ(t["group"][1].string, "E");
  EXPECT_EQ(t["env"][3].number, 1);
  EXPECT_EQ(t["step"][3].number, 1);
  EXPECT_NEAR(t["normalized_advantage"][1].number, 0.0, 1e-12);
  EXPECT_EQ(t["fragment"][4].number, 1);  // env 0 t 2: the fragment after the failure
  // Fragments: env 0 [0, 1] (q 1.5) and [2, 3] (q 6), env 1 [0, 3] (no H). k = 1 keeps id 1.
  ASSERT_EQ(j["fragments"].array.size(), 3u);
  EXPECT_TRUE(j["fragments"][0]["ends_episode"].boolean);
  EXPECT_FALSE(j["fragments"][0]["kept"].boolean);
  EXPECT_TRUE(j["fragments"][1]["kept"].boolean);
  EXPECT_EQ(j["fragments"][1]["length"].number, 2);
  EXPECT_DOUBLE_EQ(j["fragments"][1]["scores"][0]["q"].number, 6.0);
  EXPECT_EQ(j["fragments"][0]["scores"][0]["rank"].number, 1);
  EXPECT_TRUE(j["fragments"][2]["scores"].array.empty());
  EXPECT_DOUBLE_EQ(j["fragments"][2]["eta"].number, 0.5);
  ASSERT_EQ(j["bins"].array.size(), 1u);
  EXPECT_EQ(j["bins"][0]["num_pairs"].number, 2);
  EXPECT_EQ(j["bins"][0]["kept_fragments"][0].number, 1);
  EXPECT_EQ(j["pool"]["size"].number, 2);
  EXPECT_EQ(j["pool"]["indices"][0].number, 4);
  EXPECT_EQ(j["pool"]["indices"][1].number, 6);
  EXPECT_DOUBLE_EQ(j["pool"]["weights"][0].number, 0.5);
  // |D| = 8, K = 2: M = 4, M* = 1 per batch.
  ASSERT_EQ(j["mini_batches"].array.size(), 2u);
  const Json& mb = j["mini_batches"][1];
  EXPECT_EQ(mb["index"].number, 1);
  EXPECT_EQ(mb["size"].number, 4);
  EXPECT_EQ(mb["num_from_pool"].number, 1);
  EXPECT_FALSE(mb["from_pool"][0].boolean);
  EXPECT_TRUE(mb["from_pool"][3].boolean);
  EXPECT_EQ(mb["indices"][3].number, batches[1].indices[3]);
}

TEST(StarJsonTest, NonFiniteNumbersBecomeNull) {
  StarPlan plan;
  plan.num_envs = 1;
  plan.horizon = 1;
  plan.high_stats.mean = std::numeric_limits<double>::quiet_NaN();
  const std::string text = StarPlanToJson(plan);
  Json j;
  ASSERT_TRUE(Reader(text).Parse(&j)) << text;
  EXPECT_EQ(j["groups"]["high"]["mean"].kind, Json::kNull);
  EXPECT_TRUE(j["mini_batches"].array.empty());
}

}  // namespace
}  // namespace rgmt::learner
