#include <iostream>

#include "api/cli/commands.h"

int main(int argc, char** argv) {
  return segscale::cli::run(argc, argv, std::cout, std::cerr);
}
