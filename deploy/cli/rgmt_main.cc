// rgmt: the one user-facing command. Thin: dispatches to a subcommand in the deploy library.
#include <csignal>
#include <iostream>
#include <string>
#include <vector>

#include "deploy/cli/commands.h"

int main(int argc, char** argv) {
  std::signal(SIGXFSZ, SIG_IGN);  // a file size limit: the write fails with an error, no kill
  std::vector<std::string> args(argv + 1, argv + argc);
  return rgmt::deploy::RgmtMain(args);
}
