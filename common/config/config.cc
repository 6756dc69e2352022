#include "common/config/config.h"

#include <google/protobuf/descriptor.h>
#include <google/protobuf/io/tokenizer.h>
#include <google/protobuf/stubs/strutil.h>
#include <google/protobuf/text_format.h>

#include <cmath>
#include <functional>
#include <memory>
#include <sstream>

#include "common/util/files.h"
#include "common/util/log.h"
#include "proto/options.pb.h"

namespace rgmt::config {
namespace {

namespace pb = google::protobuf;

// Sets `tf` of `to` to the value of `ff` of `from` (singular scalar fields of one type).
void CopyScalar(const pb::Message& from, const pb::FieldDescriptor* ff, pb::Message* to,
                const pb::FieldDescriptor* tf) {
  const pb::Reflection* r = from.GetReflection();
  const pb::Reflection* w = to->GetReflection();
  switch (ff->cpp_type()) {
    case pb::FieldDescriptor::CPPTYPE_INT32:
      w->SetInt32(to, tf, r->GetInt32(from, ff));
      break;
    case pb::FieldDescriptor::CPPTYPE_INT64:
      w->SetInt64(to, tf, r->GetInt64(from, ff));
      break;
    case pb::FieldDescriptor::CPPTYPE_UINT32:
      w->SetUInt32(to, tf, r->GetUInt32(from, ff));
      break;
    case pb::FieldDescriptor::CPPTYPE_UINT64:
      w->SetUInt64(to, tf, r->GetUInt64(from, ff));
      break;
    case pb::FieldDescriptor::CPPTYPE_FLOAT:
      w->SetFloat(to, tf, r->GetFloat(from, ff));
      break;
    case pb::FieldDescriptor::CPPTYPE_DOUBLE:
      w->SetDouble(to, tf, r->GetDouble(from, ff));
      break;
    case pb::FieldDescriptor::CPPTYPE_BOOL:
      w->SetBool(to, tf, r->GetBool(from, ff));
      break;
    case pb::FieldDescriptor::CPPTYPE_ENUM:
      w->SetEnum(to, tf, r->GetEnum(from, ff));
      break;
    case pb::FieldDescriptor::CPPTYPE_STRING:
      w->SetString(to, tf, r->GetString(from, ff));
      break;
    case pb::FieldDescriptor::CPPTYPE_MESSAGE:
      break;
  }
}

std::string Trim(const std::string& s) {
  const size_t b = s.find_first_not_of(" \t\r\n");
  if (b == std::string::npos) return "";
  const size_t e = s.find_last_not_of(" \t\r\n");
  return s.substr(b, e - b + 1);
}

std::string LineOf(const std::string& text, int line) {
  std::istringstream in(text);
  std::string l;
  for (int i = 0; i <= line && std::getline(in, l); ++i) {
  }
  return l;
}

// Turns protobuf's parse errors into "file:line: message", naming the field on that line.
class Collector : public pb::io::ErrorCollector {
 public:
  Collector(std::string filename, const std::string& text)
      : filename_(std::move(filename)), text_(text) {}
  void AddError(int line, pb::io::ColumnNumber column, const std::string& message) override {
    std::string field = Trim(LineOf(text_, line));
    const size_t colon = field.find_first_of(":{");
    std::string name = colon == std::string::npos ? "" : Trim(field.substr(0, colon));
    std::string value = colon == std::string::npos ? "" : Trim(field.substr(colon + 1));
    std::string what = message;
    if (message.rfind("Expected integer", 0) == 0)
      what = "must be an integer";
    else if (message.rfind("Expected double", 0) == 0)
      what = "must be a number";
    else if (message.rfind("Expected identifier", 0) == 0)
      what = "must be a name";
    else if (message.find("Invalid value for boolean") != std::string::npos)
      what = "must be true or false";
    else if (message.find("Integer out of range") != std::string::npos)
      what = "is out of the integer range";
    else if (message.find("has no field named") != std::string::npos) {
      const size_t q = message.find("named \"");
      const std::string unknown =
          q == std::string::npos ? name : message.substr(q + 7, message.find('"', q + 7) - q - 7);
      errors_.push_back(filename_ + ":" + std::to_string(line + 1) + ": unknown field '" + unknown +
                        "' (" + message + ")");
      return;
    } else if (message.find("Unknown enumeration value") != std::string::npos) {
      what = "is not a known value (" + message + ")";
    }
    if (!name.empty() && what != message) {
      errors_.push_back(filename_ + ":" + std::to_string(line + 1) + ": " + name + " (" + value +
                        ") " + what);
    } else {
      errors_.push_back(filename_ + ":" + std::to_string(line + 1) + ":" +
                        std::to_string(column + 1) + ": " + message);
    }
  }
  const std::vector<std::string>& errors() const { return errors_; }

 private:
  std::string filename_;
  const std::string& text_;
  std::vector<std::string> errors_;
};

// Records "file:line" for every field present in the parse tree.
void RecordSources(const pb::Message& msg, const pb::TextFormat::ParseInfoTree* tree,
                   const std::string& prefix, const std::string& filename, FieldSources* out) {
  const pb::Reflection* refl = msg.GetReflection();
  std::vector<const pb::FieldDescriptor*> fields;
  refl->ListFields(msg, &fields);
  for (const pb::FieldDescriptor* f : fields) {
    const std::string path = prefix.empty() ? f->name() : prefix + "." + f->name();
    const int n = f->is_repeated() ? refl->FieldSize(msg, f) : 1;
    for (int i = 0; i < n; ++i) {
      const int index = f->is_repeated() ? i : -1;
      const pb::TextFormat::ParseLocation loc = tree->GetLocation(f, index);
      const std::string key = f->is_repeated() ? path + "[" + std::to_string(i) + "]" : path;
      if (loc.line >= 0) (*out)[key] = filename + ":" + std::to_string(loc.line + 1);
      if (f->is_repeated() && loc.line >= 0 && !out->count(path)) (*out)[path] = (*out)[key];
      if (f->cpp_type() == pb::FieldDescriptor::CPPTYPE_MESSAGE) {
        const pb::Message& sub =
            f->is_repeated() ? refl->GetRepeatedMessage(msg, f, i) : refl->GetMessage(msg, f);
        const pb::TextFormat::ParseInfoTree* subtree = tree->GetTreeForNested(f, index);
        if (subtree != nullptr) RecordSources(sub, subtree, key, filename, out);
      }
    }
  }
}

std::string FormatNumber(double v) {
  std::ostringstream s;
  s << v;
  return s.str();
}

double NumericValue(const pb::Message& msg, const pb::FieldDescriptor* f, int index) {
  const pb::Reflection* r = msg.GetReflection();
  const bool rep = index >= 0;
  switch (f->cpp_type()) {
    case pb::FieldDescriptor::CPPTYPE_INT32:
      return rep ? r->GetRepeatedInt32(msg, f, index) : r->GetInt32(msg, f);
    case pb::FieldDescriptor::CPPTYPE_INT64:
      return static_cast<double>(rep ? r->GetRepeatedInt64(msg, f, index) : r->GetInt64(msg, f));
    case pb::FieldDescriptor::CPPTYPE_UINT32:
      return rep ? r->GetRepeatedUInt32(msg, f, index) : r->GetUInt32(msg, f);
    case pb::FieldDescriptor::CPPTYPE_UINT64:
      return static_cast<double>(rep ? r->GetRepeatedUInt64(msg, f, index) : r->GetUInt64(msg, f));
    case pb::FieldDescriptor::CPPTYPE_FLOAT:
      return rep ? r->GetRepeatedFloat(msg, f, index) : r->GetFloat(msg, f);
    case pb::FieldDescriptor::CPPTYPE_DOUBLE:
      return rep ? r->GetRepeatedDouble(msg, f, index) : r->GetDouble(msg, f);
    default:
      return 0;
  }
}

bool IsNumeric(const pb::FieldDescriptor* f) {
  switch (f->cpp_type()) {
    case pb::FieldDescriptor::CPPTYPE_INT32:
    case pb::FieldDescriptor::CPPTYPE_INT64:
    case pb::FieldDescriptor::CPPTYPE_UINT32:
    case pb::FieldDescriptor::CPPTYPE_UINT64:
    case pb::FieldDescriptor::CPPTYPE_FLOAT:
    case pb::FieldDescriptor::CPPTYPE_DOUBLE:
      return true;
    default:
      return false;
  }
}

class Checker {
 public:
  Checker(const FieldSources& sources, std::string default_where)
      : sources_(sources), default_where_(std::move(default_where)) {}

  std::string Where(const std::string& path) const {
    if (auto it = sources_.find(path); it != sources_.end()) return it->second;
    // A repeated element inherits its field's source.
    if (const size_t b = path.rfind('['); b != std::string::npos) {
      if (auto it = sources_.find(path.substr(0, b)); it != sources_.end()) return it->second;
    }
    return default_where_;
  }
  void Fail(const std::string& path, const std::string& value, const std::string& rule) {
    errors_.push_back(Where(path) + ": " + path + " (" + value + ") " + rule);
  }

  // Walks every field (defaults included) checking the (ge|gt|le|lt|nonempty) options.
  void Walk(const pb::Message& msg, const std::string& prefix) {
    const pb::Descriptor* d = msg.GetDescriptor();
    const pb::Reflection* r = msg.GetReflection();
    for (int i = 0; i < d->field_count(); ++i) {
      const pb::FieldDescriptor* f = d->field(i);
      const std::string path = prefix.empty() ? f->name() : prefix + "." + f->name();
      const pb::FieldOptions& opt = f->options();
      if (f->cpp_type() == pb::FieldDescriptor::CPPTYPE_MESSAGE) {
        if (f->is_repeated()) {
          for (int k = 0; k < r->FieldSize(msg, f); ++k) {
            Walk(r->GetRepeatedMessage(msg, f, k), path + "[" + std::to_string(k) + "]");
          }
        } else {
          Walk(r->GetMessage(msg, f), path);
        }
        continue;
      }
      if (opt.GetExtension(nonempty)) {
        if (f->is_repeated() ? r->FieldSize(msg, f) == 0
                             : (f->cpp_type() == pb::FieldDescriptor::CPPTYPE_STRING &&
                                r->GetString(msg, f).empty())) {
          Fail(path, "", "must not be empty");
        }
      }
      if (!IsNumeric(f)) continue;
      const int n = f->is_repeated() ? r->FieldSize(msg, f) : 1;
      for (int k = 0; k < n; ++k) {
        const int index = f->is_repeated() ? k : -1;
        const std::string p = f->is_repeated() ? path + "[" + std::to_string(k) + "]" : path;
        const double v = NumericValue(msg, f, index);
        const std::string vs = FormatNumber(v);
        if (!std::isfinite(v)) Fail(p, vs, "must be finite");
        if (opt.HasExtension(ge) && !(v >= opt.GetExtension(ge)))
          Fail(p, vs, "must be >= " + FormatNumber(opt.GetExtension(ge)));
        if (opt.HasExtension(gt) && !(v > opt.GetExtension(gt)))
          Fail(p, vs, "must be > " + FormatNumber(opt.GetExtension(gt)));
        if (opt.HasExtension(le) && !(v <= opt.GetExtension(le)))
          Fail(p, vs, "must be <= " + FormatNumber(opt.GetExtension(le)));
        if (opt.HasExtension(lt) && !(v < opt.GetExtension(lt)))
          Fail(p, vs, "must be < " + FormatNumber(opt.GetExtension(lt)));
      }
    }
  }

  // "path (lo) must be <= other (hi)" for a [lo, hi] pair of fields.
  void Ordered(const std::string& lo_path, double lo, const std::string& hi_path, double hi) {
    if (lo > hi)
      Fail(lo_path, FormatNumber(lo), "must be <= " + hi_path + " (" + FormatNumber(hi) + ")");
  }

  const std::vector<std::string>& errors() const { return errors_; }

 private:
  const FieldSources& sources_;
  std::string default_where_;
  std::vector<std::string> errors_;
};

void CrossChecks(const RunConfig& c, Checker* ck) {
  const RandomizationConfig& dr = c.env().randomization();
  const std::string r = "env.randomization.";
  ck->Ordered(r + "friction_min", dr.friction_min(), r + "friction_max", dr.friction_max());
  ck->Ordered(r + "added_base_mass_min_kg", dr.added_base_mass_min_kg(),
              r + "added_base_mass_max_kg", dr.added_base_mass_max_kg());
  ck->Ordered(r + "motor_strength_min", dr.motor_strength_min(), r + "motor_strength_max",
              dr.motor_strength_max());
  ck->Ordered(r + "pd_gain_scale_min", dr.pd_gain_scale_min(), r + "pd_gain_scale_max",
              dr.pd_gain_scale_max());
  ck->Ordered(r + "armature_scale_min", dr.armature_scale_min(), r + "armature_scale_max",
              dr.armature_scale_max());
  ck->Ordered(r + "push_interval_min_s", dr.push_interval_min_s(), r + "push_interval_max_s",
              dr.push_interval_max_s());
  const PpoConfig& p = c.ppo();
  ck->Ordered("ppo.lr_min", p.lr_min(), "ppo.lr_max", p.lr_max());
  ck->Ordered("ppo.lr_min", p.lr_min(), "ppo.learning_rate", p.learning_rate());
  ck->Ordered("ppo.learning_rate", p.learning_rate(), "ppo.lr_max", p.lr_max());
  ck->Ordered("pace.lambda_base", c.pace().lambda_base(), "pace.lambda_max", c.pace().lambda_max());
  if (c.sampling().bin_duration_s() <
      c.env().control().physics_dt_s() * c.env().control().decimation()) {
    ck->Fail("sampling.bin_duration_s", FormatNumber(c.sampling().bin_duration_s()),
             "must be at least one policy step");
  }
  const PolicyConfig& pol = c.policy();
  auto dims = [&](const std::string& name, const pb::RepeatedField<int32_t>& v, int first,
                  int min_size) {
    if (v.size() < min_size) {
      ck->Fail("policy." + name, std::to_string(v.size()) + " entries",
               "must have at least " + std::to_string(min_size));
      return;
    }
    if (first > 0 && v.Get(0) != first) {
      ck->Fail("policy." + name + "[0]", std::to_string(v.Get(0)),
               "must be " + std::to_string(first) + " (the input size)");
    }
    for (int i = 0; i < v.size(); ++i) {
      if (v.Get(i) < 1)
        ck->Fail("policy." + name + "[" + std::to_string(i) + "]", std::to_string(v.Get(i)),
                 "must be >= 1");
    }
  };
  dims("state_encoder_dims", pol.state_encoder_dims(), 64, 2);
  dims("action_encoder_dims", pol.action_encoder_dims(), 29, 2);
  dims("command_encoder_dims", pol.command_encoder_dims(), 38, 2);
  dims("actor_hidden_dims", pol.actor_hidden_dims(), 0, 1);
  dims("critic_hidden_dims", pol.critic_hidden_dims(), 0, 1);
  if (pol.state_encoder_dims_size() > 0 && pol.action_encoder_dims_size() > 0 &&
      pol.command_encoder_dims_size() > 0) {
    const int latent = pol.state_encoder_dims(pol.state_encoder_dims_size() - 1);
    const int a_out = pol.action_encoder_dims(pol.action_encoder_dims_size() - 1);
    const int g_out = pol.command_encoder_dims(pol.command_encoder_dims_size() - 1);
    if (a_out != latent)
      ck->Fail("policy.action_encoder_dims", std::to_string(a_out) + " output",
               "must equal the state encoder output (" + std::to_string(latent) + ")");
    if (g_out != latent)
      ck->Fail("policy.command_encoder_dims", std::to_string(g_out) + " output",
               "must equal the state encoder output (" + std::to_string(latent) + ")");
    // Heads < 1 are refused by their own bound above; no division by them here.
    if (pol.history_heads() > 0 && latent % pol.history_heads() != 0)
      ck->Fail("policy.history_heads", std::to_string(pol.history_heads()),
               "must divide the latent size " + std::to_string(latent));
    if (pol.cross_attention_heads() > 0 && latent % pol.cross_attention_heads() != 0)
      ck->Fail("policy.cross_attention_heads", std::to_string(pol.cross_attention_heads()),
               "must divide the latent size " + std::to_string(latent));
    if (pol.use_fsq() && int64_t{pol.fsq_tokens()} * pol.fsq_token_dim() != latent) {
      ck->Fail("policy.fsq_token_dim", std::to_string(pol.fsq_token_dim()),
               "times policy.fsq_tokens (" + std::to_string(pol.fsq_tokens()) +
                   ") must equal the latent size " + std::to_string(latent));
    }
  }
  if (!c.runtime().sync() && c.runtime().max_policy_lag() < 1) {
    ck->Fail("runtime.max_policy_lag", std::to_string(c.runtime().max_policy_lag()),
             "must be >= 1 in async mode (runtime.sync false)");
  }
  if (c.runtime().gemm_backend() == GEMM_BACKEND_UNSET)
    ck->Fail("runtime.gemm_backend", "GEMM_BACKEND_UNSET", "must be GEMM_ONEDNN or GEMM_EIGEN");
  if (c.runtime().learner_precision() == LEARNER_PRECISION_UNSET) {
    ck->Fail("runtime.learner_precision", "LEARNER_PRECISION_UNSET", "must be FP32 or BF16");
  }
  if (c.runtime().learner_precision() == BF16 && c.runtime().gemm_backend() != GEMM_ONEDNN) {
    ck->Fail("runtime.learner_precision", "BF16", "needs runtime.gemm_backend GEMM_ONEDNN");
  }
  if (c.runtime().bus().transport() == UDP && c.runtime().bus().discovery_server().empty() &&
      c.runtime().bus().initial_peers().empty()) {
    ck->Fail("runtime.bus.discovery_server", "",
             "or runtime.bus.initial_peers must be set with runtime.bus.transport UDP");
  }
  if (!c.runtime().bus().discovery_server().empty() && !c.runtime().bus().initial_peers().empty()) {
    ck->Fail("runtime.bus.initial_peers", c.runtime().bus().initial_peers(),
             "and runtime.bus.discovery_server exclude each other");
  }
  if (!c.runtime().security().dir().empty() && !c.runtime().bus().discovery_server().empty()) {
    ck->Fail("runtime.bus.discovery_server", c.runtime().bus().discovery_server(),
             "cannot be used with runtime.security.dir: Fast DDS 2.9.1 cannot secure its Discovery "
             "Server "
             "(2.10 can); give the hosts as runtime.bus.initial_peers");
  }
}

Status JoinErrors(const std::vector<std::string>& errors) {
  if (errors.empty()) return OkStatus();
  std::string all;
  for (const std::string& e : errors) all += (all.empty() ? "" : "\n") + e;
  return InvalidArgumentError(all);
}

}  // namespace

void ApplyDefaults(RunConfig* c) {
  PolicyConfig* p = c->mutable_policy();
  auto fill = [](pb::RepeatedField<int32_t>* f, std::initializer_list<int> v) {
    if (f->empty()) f->Add(v.begin(), v.end());
  };
  fill(p->mutable_state_encoder_dims(), {64, 128, 64});
  fill(p->mutable_action_encoder_dims(), {29, 64, 64});
  fill(p->mutable_command_encoder_dims(), {38, 128, 64});
  fill(p->mutable_actor_hidden_dims(), {1024, 1024, 512, 256});
  fill(p->mutable_critic_hidden_dims(), {1024, 1024, 512, 512});
}

Status ApplyOverride(const std::string& assignment, RunConfig* config, FieldSources* sources) {
  const std::string where = "--set " + assignment;
  const size_t eq = assignment.find('=');
  if (eq == std::string::npos || eq == 0)
    return InvalidArgumentError(where + ": must be path=value");
  const std::string path = Trim(assignment.substr(0, eq));
  const std::string value = Trim(assignment.substr(eq + 1));
  pb::Message* msg = config;
  std::string walked;
  size_t start = 0;
  while (true) {
    const size_t dot = path.find('.', start);
    const std::string name =
        path.substr(start, dot == std::string::npos ? std::string::npos : dot - start);
    const pb::FieldDescriptor* f = msg->GetDescriptor()->FindFieldByName(name);
    if (f == nullptr) {
      return InvalidArgumentError(where + ": no field '" + name + "' in " +
                                  (walked.empty() ? "the run config" : walked));
    }
    walked += (walked.empty() ? "" : ".") + name;
    if (dot == std::string::npos) {
      if (f->cpp_type() == pb::FieldDescriptor::CPPTYPE_MESSAGE) {
        return InvalidArgumentError(where + ": " + walked + " is a message; set one of its fields");
      }
      std::string text = value;
      if (f->cpp_type() == pb::FieldDescriptor::CPPTYPE_STRING && !f->is_repeated() &&
          (text.empty() || (text.front() != '"' && text.front() != '\''))) {
        text = "\"" + pb::CEscape(text) + "\"";
      }
      if (f->is_repeated()) {
        msg->GetReflection()->ClearField(msg, f);
        if (f->cpp_type() == pb::FieldDescriptor::CPPTYPE_STRING &&
            (text.empty() || text.front() != '[')) {
          // a,b,c -> ["a", "b", "c"]
          std::string quoted;
          size_t begin = 0;
          while (begin <= text.size()) {
            const size_t comma = std::min(text.find(',', begin), text.size());
            quoted += (quoted.empty() ? "" : ", ") + std::string("\"") +
                      pb::CEscape(Trim(text.substr(begin, comma - begin))) + "\"";
            begin = comma + 1;
          }
          text = quoted;
        }
        if (text.empty() || text.front() != '[') text = "[" + text + "]";
      }
      const std::string line = name + ": " + text;
      pb::TextFormat::Parser parser;
      Collector collector("--set", line);
      parser.RecordErrorsTo(&collector);
      std::unique_ptr<pb::Message> tmp(msg->New());
      if (!parser.ParseFromString(line, tmp.get())) {
        std::string why = collector.errors().empty() ? "cannot parse" : collector.errors().front();
        // Reduce "--set:1: name (value) must be ..." to the rule.
        const size_t rule = why.find(") ");
        why = rule == std::string::npos ? why : why.substr(rule + 2);
        return InvalidArgumentError(where + ": " + walked + " (" + value + ") " + why);
      }
      msg->MergeFrom(*tmp);
      (*sources)[walked] = "--set " + walked;
      return OkStatus();
    }
    if (f->cpp_type() != pb::FieldDescriptor::CPPTYPE_MESSAGE || f->is_repeated()) {
      return InvalidArgumentError(where + ": " + walked + " has no fields");
    }
    msg = msg->GetReflection()->MutableMessage(msg, f);
    start = dot + 1;
  }
}

namespace {

// Replaces in `base` what `layer` sets: a repeated field set in `layer` replaces base's
// (instead of protobuf's append), sub-messages merge field by field, scalars overwrite.
void Overlay(const pb::Message& layer, pb::Message* base) {
  const pb::Descriptor* d = layer.GetDescriptor();
  const pb::Reflection* r = layer.GetReflection();
  const pb::Reflection* br = base->GetReflection();
  for (int i = 0; i < d->field_count(); ++i) {
    const pb::FieldDescriptor* f = d->field(i);
    if (f->is_repeated()) {
      const int n = r->FieldSize(layer, f);
      if (n == 0) continue;
      br->ClearField(base, f);
      for (int k = 0; k < n; ++k) {
        switch (f->cpp_type()) {
          case pb::FieldDescriptor::CPPTYPE_INT32:
            br->AddInt32(base, f, r->GetRepeatedInt32(layer, f, k));
            break;
          case pb::FieldDescriptor::CPPTYPE_INT64:
            br->AddInt64(base, f, r->GetRepeatedInt64(layer, f, k));
            break;
          case pb::FieldDescriptor::CPPTYPE_UINT32:
            br->AddUInt32(base, f, r->GetRepeatedUInt32(layer, f, k));
            break;
          case pb::FieldDescriptor::CPPTYPE_UINT64:
            br->AddUInt64(base, f, r->GetRepeatedUInt64(layer, f, k));
            break;
          case pb::FieldDescriptor::CPPTYPE_FLOAT:
            br->AddFloat(base, f, r->GetRepeatedFloat(layer, f, k));
            break;
          case pb::FieldDescriptor::CPPTYPE_DOUBLE:
            br->AddDouble(base, f, r->GetRepeatedDouble(layer, f, k));
            break;
          case pb::FieldDescriptor::CPPTYPE_BOOL:
            br->AddBool(base, f, r->GetRepeatedBool(layer, f, k));
            break;
          case pb::FieldDescriptor::CPPTYPE_ENUM:
            br->AddEnum(base, f, r->GetRepeatedEnum(layer, f, k));
            break;
          case pb::FieldDescriptor::CPPTYPE_STRING:
            br->AddString(base, f, r->GetRepeatedString(layer, f, k));
            break;
          case pb::FieldDescriptor::CPPTYPE_MESSAGE:
            br->AddMessage(base, f)->CopyFrom(r->GetRepeatedMessage(layer, f, k));
            break;
        }
      }
      continue;
    }
    if (!r->HasField(layer, f)) continue;
    if (f->cpp_type() == pb::FieldDescriptor::CPPTYPE_MESSAGE) {
      Overlay(r->GetMessage(layer, f), br->MutableMessage(base, f));
    } else {
      CopyScalar(layer, f, base, f);
    }
  }
}

}  // namespace

// Where both places of a field are set, the old one wins (it was named on purpose).
Status MigrateMovedFields(pb::Message* msg, const std::string& prefix, FieldSources* sources) {
  const pb::Descriptor* d = msg->GetDescriptor();
  const pb::Reflection* r = msg->GetReflection();
  for (int i = 0; i < d->field_count(); ++i) {
    const pb::FieldDescriptor* f = d->field(i);
    if (f->is_repeated()) continue;
    const std::string path = prefix + f->name();
    if (f->cpp_type() == pb::FieldDescriptor::CPPTYPE_MESSAGE) {
      if (r->HasField(*msg, f))
        RGMT_RETURN_IF_ERROR(MigrateMovedFields(r->MutableMessage(msg, f), path + ".", sources));
      continue;
    }
    if (!f->options().HasExtension(moved_to) || !r->HasField(*msg, f)) continue;
    // Walk to the new place: "a.b" is field b of the sub-message field a of `msg`.
    const std::string to = f->options().GetExtension(moved_to);
    pb::Message* target = msg;
    const pb::FieldDescriptor* tf = nullptr;
    for (size_t start = 0;;) {
      const size_t dot = to.find('.', start);
      tf = target->GetDescriptor()->FindFieldByName(to.substr(start, dot - start));
      if (tf == nullptr || dot == std::string::npos) break;
      target = target->GetReflection()->MutableMessage(target, tf);
      start = dot + 1;
    }
    if (tf == nullptr || tf->cpp_type() != f->cpp_type() || tf->is_repeated())
      return InternalError(path + ": moved_to (" + to + ") names no field of its type");
    CopyScalar(*msg, f, target, tf);
    r->ClearField(msg, f);
    const std::string new_path = prefix + to;
    if (auto it = sources->find(path); it != sources->end()) {
      RGMT_LOG(WARNING) << it->second << ": " << path << " is now " << new_path
                        << " (read as that; the old name will go)";
      (*sources)[new_path] = it->second;
      sources->erase(it);
    }
  }
  return OkStatus();
}

StatusOr<RunConfig> ParseRunConfigLayers(
    const std::vector<std::pair<std::string, std::string>>& layers,
    const std::vector<std::string>& overrides) {
  RunConfig config;
  FieldSources sources;
  std::string last = "defaults";
  for (const auto& [text, filename] : layers) {
    RunConfig layer;
    pb::TextFormat::Parser parser;
    Collector collector(filename, text);
    parser.RecordErrorsTo(&collector);
    pb::TextFormat::ParseInfoTree tree;
    parser.WriteLocationsTo(&tree);
    if (!parser.ParseFromString(text, &layer)) {
      return JoinErrors(collector.errors().empty()
                            ? std::vector<std::string>{filename + ": cannot parse"}
                            : collector.errors());
    }
    RecordSources(layer, &tree, "", filename, &sources);
    Overlay(layer, &config);
    last = filename;
  }
  for (const std::string& o : overrides) RGMT_RETURN_IF_ERROR(ApplyOverride(o, &config, &sources));
  RGMT_RETURN_IF_ERROR(MigrateMovedFields(&config, "", &sources));
  ApplyDefaults(&config);
  RGMT_RETURN_IF_ERROR(ValidateRunConfig(config, sources, last));
  return config;
}

StatusOr<RunConfig> ParseRunConfig(const std::string& text, const std::string& filename,
                                   const std::vector<std::string>& overrides) {
  return ParseRunConfigLayers({{text, filename}}, overrides);
}

StatusOr<RunConfig> LoadRunConfig(const std::string& path,
                                  const std::vector<std::string>& overrides) {
  if (path.empty()) return ParseRunConfig("", "defaults", overrides);
  std::vector<std::pair<std::string, std::string>> layers;
  size_t start = 0;
  while (start <= path.size()) {
    size_t comma = path.find(',', start);
    if (comma == std::string::npos) comma = path.size();
    const std::string file = path.substr(start, comma - start);
    if (file.empty())
      return InvalidArgumentError("--config (" + path + "): an empty file name in the list");
    StatusOr<std::string> text = ReadFile(file);
    if (!text.ok()) return text.status();
    layers.push_back({std::move(*text), file});
    start = comma + 1;
  }
  return ParseRunConfigLayers(layers, overrides);
}

Status ValidateRunConfig(const RunConfig& config, const FieldSources& sources,
                         const std::string& default_where) {
  Checker checker(sources, default_where);
  checker.Walk(config, "");
  CrossChecks(config, &checker);
  return JoinErrors(checker.errors());
}

std::string ToText(const RunConfig& config) {
  pb::TextFormat::Printer printer;
  std::string out;
  // Print defaults too: copy with every scalar explicitly set.
  RunConfig full = config;
  std::function<void(pb::Message*)> touch = [&](pb::Message* m) {
    const pb::Descriptor* d = m->GetDescriptor();
    const pb::Reflection* r = m->GetReflection();
    for (int i = 0; i < d->field_count(); ++i) {
      const pb::FieldDescriptor* f = d->field(i);
      if (f->is_repeated()) {
        if (f->cpp_type() == pb::FieldDescriptor::CPPTYPE_MESSAGE) {
          for (int k = 0; k < r->FieldSize(*m, f); ++k) touch(r->MutableRepeatedMessage(m, f, k));
        }
        continue;
      }
      if (f->cpp_type() == pb::FieldDescriptor::CPPTYPE_MESSAGE) {
        touch(r->MutableMessage(m, f));
        continue;
      }
      // A moved field's old place stays unset: the text shows the new place only.
      if (r->HasField(*m, f) || f->options().HasExtension(moved_to)) continue;
      CopyScalar(*m, f, m, f);
    }
  };
  touch(&full);
  printer.PrintToString(full, &out);
  return out;
}

}  // namespace rgmt::config
