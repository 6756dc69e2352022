// rgmt: the one user-facing command. Thin: dispatches to a subcommand in the deploy library.
#include <iostream>
#include <string>
#include <vector>

#include "deploy/commands.h"

int main(int argc, char** argv) {
  std::vector<std::string> args(argv + 1, argv + argc);
  return rgmt::deploy::RgmtMain(args);
}
