// A small command-line flag parser with --help, shared by every main and subcommand.
//   FlagParser flags("rgmt motion import", "Imports G1 CSV motions into a motion library.");
//   std::string out; double fps = 50;
//   flags.AddString("o", &out, "output motion library file", /*required=*/true);
//   flags.AddDouble("fps", &fps, "input frame rate (Hz)");
//   RGMT_RETURN_IF_ERROR(flags.Parse(args));  // args without the program/subcommand names
//   if (flags.help_requested()) { std::cout << flags.Help(); return 0; }
// Flags are "--name value", "--name=value" or "-o value"; bools take no value ("--no-x" sets
// false). Repeatable flags collect every value. Words that are not flags are positionals.
#ifndef RGMT_COMMON_UTIL_FLAGS_H_
#define RGMT_COMMON_UTIL_FLAGS_H_

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "common/util/status.h"

namespace rgmt {

class FlagParser {
 public:
  FlagParser(std::string usage, std::string description);

  void AddString(const std::string& name, std::string* value, const std::string& help,
                 bool required = false);
  void AddInt(const std::string& name, int64_t* value, const std::string& help,
              bool required = false);
  void AddDouble(const std::string& name, double* value, const std::string& help,
                 bool required = false);
  void AddBool(const std::string& name, bool* value, const std::string& help);
  // A flag that may be given several times; each value is appended.
  void AddRepeated(const std::string& name, std::vector<std::string>* values,
                   const std::string& help);
  // Positional arguments: `name` and `help` are shown in the usage; min_count enforced.
  void SetPositionals(const std::string& name, std::vector<std::string>* values,
                      const std::string& help, int min_count = 0);

  // Parses `args`. Errors (kInvalidArgument) name the flag and the rule, e.g.
  // "--fps (abc) must be a number", "unknown flag --fsp", "--o is required".
  // After "--help" / "-h" nothing is required and help_requested() is true.
  Status Parse(const std::vector<std::string>& args);
  bool help_requested() const { return help_; }
  // The usage line, description and one line per flag with its default.
  std::string Help() const;

 private:
  enum class Kind { kString, kInt, kDouble, kBool, kRepeated };
  struct Flag {
    std::string name;
    Kind kind;
    void* target;
    std::string help;
    bool required;
    bool seen = false;
    std::string default_text;
  };
  Flag* Find(const std::string& name);
  Status Assign(Flag& flag, const std::string& text);

  std::string usage_;
  std::string description_;
  std::vector<Flag> flags_;
  std::vector<std::string>* positionals_ = nullptr;
  std::string positional_name_;
  std::string positional_help_;
  int positional_min_ = 0;
  bool help_ = false;
};

}  // namespace rgmt

#endif  // RGMT_COMMON_UTIL_FLAGS_H_
