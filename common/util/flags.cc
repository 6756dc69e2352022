#include "common/util/flags.h"

#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <sstream>

namespace rgmt {

FlagParser::FlagParser(std::string usage, std::string description)
    : usage_(std::move(usage)), description_(std::move(description)) {}

void FlagParser::AddString(const std::string& name, std::string* value, const std::string& help,
                           bool required) {
  flags_.push_back({name, Kind::kString, value, help, required, false, *value});
}
void FlagParser::AddInt(const std::string& name, int64_t* value, const std::string& help,
                        bool required) {
  flags_.push_back({name, Kind::kInt, value, help, required, false, std::to_string(*value)});
}
void FlagParser::AddDouble(const std::string& name, double* value, const std::string& help,
                           bool required) {
  std::ostringstream s;
  s << *value;
  flags_.push_back({name, Kind::kDouble, value, help, required, false, s.str()});
}
void FlagParser::AddBool(const std::string& name, bool* value, const std::string& help) {
  flags_.push_back({name, Kind::kBool, value, help, false, false, *value ? "true" : "false"});
}
void FlagParser::AddRepeated(const std::string& name, std::vector<std::string>* values,
                             const std::string& help) {
  flags_.push_back({name, Kind::kRepeated, values, help, false, false, ""});
}
void FlagParser::SetPositionals(const std::string& name, std::vector<std::string>* values,
                                const std::string& help, int min_count) {
  positionals_ = values;
  positional_name_ = name;
  positional_help_ = help;
  positional_min_ = min_count;
}

FlagParser::Flag* FlagParser::Find(const std::string& name) {
  for (Flag& f : flags_) {
    if (f.name == name) return &f;
  }
  return nullptr;
}

Status FlagParser::Assign(Flag& flag, const std::string& text) {
  const std::string where = "--" + flag.name + " (" + text + ")";
  switch (flag.kind) {
    case Kind::kString:
      *static_cast<std::string*>(flag.target) = text;
      break;
    case Kind::kRepeated:
      static_cast<std::vector<std::string>*>(flag.target)->push_back(text);
      break;
    case Kind::kInt: {
      char* end = nullptr;
      errno = 0;
      const long long v = std::strtoll(text.c_str(), &end, 10);
      if (text.empty() || *end != '\0' || errno == ERANGE) {
        return InvalidArgumentError(where + " must be an integer");
      }
      *static_cast<int64_t*>(flag.target) = v;
      break;
    }
    case Kind::kDouble: {
      char* end = nullptr;
      const double v = std::strtod(text.c_str(), &end);
      if (text.empty() || *end != '\0' || !std::isfinite(v)) {
        return InvalidArgumentError(where + " must be a finite number");
      }
      *static_cast<double*>(flag.target) = v;
      break;
    }
    case Kind::kBool:
      if (text == "true" || text == "1")
        *static_cast<bool*>(flag.target) = true;
      else if (text == "false" || text == "0")
        *static_cast<bool*>(flag.target) = false;
      else
        return InvalidArgumentError(where + " must be true or false");
      break;
  }
  flag.seen = true;
  return OkStatus();
}

Status FlagParser::Parse(const std::vector<std::string>& args) {
  std::vector<std::string> positionals;
  for (size_t i = 0; i < args.size(); ++i) {
    const std::string& arg = args[i];
    if (arg == "--help" || arg == "-h") {
      help_ = true;
      return OkStatus();
    }
    if (arg == "--") {
      for (size_t j = i + 1; j < args.size(); ++j) positionals.push_back(args[j]);
      break;
    }
    if (arg.size() < 2 || arg[0] != '-') {
      positionals.push_back(arg);
      continue;
    }
    std::string name = arg.substr(arg[1] == '-' ? 2 : 1);
    std::string value;
    bool has_value = false;
    if (const size_t eq = name.find('='); eq != std::string::npos) {
      value = name.substr(eq + 1);
      name = name.substr(0, eq);
      has_value = true;
    }
    Flag* flag = Find(name);
    if (flag == nullptr && name.rfind("no-", 0) == 0) {
      Flag* neg = Find(name.substr(3));
      if (neg != nullptr && neg->kind == Kind::kBool && !has_value) {
        *static_cast<bool*>(neg->target) = false;
        neg->seen = true;
        continue;
      }
    }
    if (flag == nullptr) return InvalidArgumentError("unknown flag --" + name + " (see --help)");
    if (flag->kind == Kind::kBool && !has_value) {
      *static_cast<bool*>(flag->target) = true;
      flag->seen = true;
      continue;
    }
    if (!has_value) {
      if (i + 1 >= args.size()) return InvalidArgumentError("--" + name + " needs a value");
      value = args[++i];
    }
    RGMT_RETURN_IF_ERROR(Assign(*flag, value));
  }
  for (const Flag& f : flags_) {
    if (f.required && !f.seen) return InvalidArgumentError("--" + f.name + " is required");
  }
  if (positionals_ != nullptr) {
    if (static_cast<int>(positionals.size()) < positional_min_) {
      return InvalidArgumentError("expected at least " + std::to_string(positional_min_) + " " +
                                  positional_name_ + " argument(s)");
    }
    *positionals_ = positionals;
  } else if (!positionals.empty()) {
    return InvalidArgumentError("unexpected argument '" + positionals[0] + "' (see --help)");
  }
  return OkStatus();
}

std::string FlagParser::Help() const {
  std::ostringstream out;
  out << "usage: " << usage_ << "\n\n" << description_ << "\n";
  if (positionals_ != nullptr)
    out << "\n  " << positional_name_ << "  " << positional_help_ << "\n";
  if (!flags_.empty()) out << "\nflags:\n";
  for (const Flag& f : flags_) {
    std::string left = "  --" + f.name;
    switch (f.kind) {
      case Kind::kString:
        left += " STR";
        break;
      case Kind::kInt:
        left += " N";
        break;
      case Kind::kDouble:
        left += " X";
        break;
      case Kind::kRepeated:
        left += " STR (repeatable)";
        break;
      case Kind::kBool:
        break;
    }
    if (left.size() < 30)
      left.resize(30, ' ');
    else
      left += "  ";
    out << left << f.help;
    if (f.required)
      out << " (required)";
    else if (!f.default_text.empty() && f.kind != Kind::kRepeated)
      out << " [default " << f.default_text << "]";
    out << "\n";
  }
  out << "  --help                      show this help\n";
  return out.str();
}

}  // namespace rgmt
