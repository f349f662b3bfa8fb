// Subcommand registration for the sylva binary.
//
// Each cli_*.cpp defines its subcommands and registers them with SYLVA_REGISTER_COMMAND, so adding
// a subcommand never touches main.cpp. A subcommand's callback stores its exit status in CliState.
#pragma once

#include <CLI/CLI.hpp>
#include <functional>
#include <string>
#include <vector>

#include "rt/pipeline/config_loader.hpp"

namespace sylva::cli {

/// Exit statuses of the sylva binary.
inline constexpr int kExitOk = 0;
inline constexpr int kExitFailure = 1;  ///< the work failed (I/O, processing)
inline constexpr int kExitUsage = 2;    ///< bad command line or configuration: nothing was started

struct CliState {
  int exit_status = kExitOk;
};

using CommandAdder = void (*)(CLI::App& app, CliState& state);

/// Registered subcommand adders with their sort keys (the order in `sylva --help`).
std::vector<std::pair<int, CommandAdder>>& command_registry();

struct CommandRegistration {
  CommandRegistration(int order, CommandAdder adder) {
    command_registry().emplace_back(order, adder);
  }
};

/// Registers `adder` (a function `void(CLI::App&, CliState&)`); `order` sorts `sylva --help`.
#define SYLVA_REGISTER_COMMAND(order, adder) \
  static const ::sylva::cli::CommandRegistration sylva_command_registration_##adder { order, adder }

/// Runs this binary with `args` and waits; returns its exit status. With a `log_path` the child's
/// stdout and stderr go to that file (created or truncated), else they are inherited.
int run_self(const std::vector<std::string>& args, const std::string& log_path = {});

/// The configuration in `path`, or the embedded default when `path` is empty.
Result<SylvaConfig> load_config_or_default(const std::string& path);

}  // namespace sylva::cli
