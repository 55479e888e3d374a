// The simulated lab's options shared by `mcloc sim` and `mcloc evaluate`: camera timing, path
// speed and the one-camera stretch.
#pragma once

#include "command.hpp"

#include "multicam_localization/sim/lab_params.hpp"

#include <vector>

namespace mcl::tools {

// The default lab with --cameras N cameras (1..8, default 4). Throws UsageError.
sim::LabParams default_lab_from_args(const ParsedArgs& args);

// --timing NAME, --speed-mps V, --blind-all-but CAM [--blind-from S] [--blind-until S] into `config`.
// Throws UsageError naming the option.
void apply_lab_args(const ParsedArgs& args, sim::LabParams& config);

// Their OptionSpecs, to append to a command's options.
std::vector<OptionSpec> lab_arg_specs();
// `options` followed by lab_arg_specs().
std::vector<OptionSpec> with_lab_args(std::vector<OptionSpec> options);

// The usage fragment: "[--cameras N] [--timing NAME] [--speed-mps V] [--blind-all-but CAM ...]".
extern const char* const kLabArgsUsage;

}  // namespace mcl::tools
