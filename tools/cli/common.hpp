#pragma once
// Pieces shared by the bmm subcommands: how a subcommand is registered, strict option parsing,
// reading inputs ("-" = standard input) and writing JSON / CSV to standard output.
#include "bmm/io/text.hpp"
#include "bmm/models/bingham.hpp"

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <cstdint>
#include <functional>
#include <initializer_list>
#include <string>
#include <string_view>
#include <vector>

namespace bmm::cli {

/// A subcommand and what to do once the command line parsed into it.
struct Command {
  CLI::App* app = nullptr;
  std::function<void()> run;
};
using Commands = std::vector<Command>;

// Registration, one per file.
void add_normconst_command(CLI::App& app, Commands& commands);
void add_sample_command(CLI::App& app, Commands& commands);
void add_fit_command(CLI::App& app, Commands& commands);
void add_distribution_commands(CLI::App& app, Commands& commands);  // product, kl, entropy
void add_fuse_command(CLI::App& app, Commands& commands);
void add_synth_command(CLI::App& app, Commands& commands);
void add_sweep_command(CLI::App& app, Commands& commands);
void add_egi_command(CLI::App& app, Commands& commands);          // egi.cpp
void add_plot_errors_command(CLI::App& app, Commands& commands);  // plot.cpp

/// The exit status of every failure.
constexpr int kExitError = 2;
/// Writes the one error line "bmm[ COMMAND]: error: MESSAGE" to standard error and returns kExitError.
/// One printable line whatever the message: newlines and control bytes are replaced, long messages cut.
int report_error(const std::string& command, std::string message);

/// Throws std::invalid_argument("WHAT is required") if `value` is empty. Used instead of CLI11's
/// required(), which CLI11 checks before unknown arguments and so would hide "--bogus" behind it.
void require(const std::string& value, std::string_view what);
/// Exactly `count` comma-separated finite numbers; throws std::invalid_argument naming `flag`.
std::vector<double> parse_numbers(const std::string& text, std::size_t count, std::string_view flag);
/// A non-negative integer (decimal digits only) that fits `max`; throws naming `flag`.
std::uint64_t parse_count(const std::string& text, std::string_view flag, std::uint64_t max = UINT64_MAX);

/// `v` with up to 10 significant digits, for messages.
std::string format_number(double v);
/// The unit quaternion (w, x, y, z) = v[0..3], normalized; std::invalid_argument naming `what` if
/// its norm is not within kUnitNormTolerance of 1.
Quaternion unit_quaternion(const std::vector<double>& v, const std::string& what);

/// An input's bytes and the name errors should give it.
struct Input {
  std::string text;
  std::string source;
};
/// The environment variable that sets the size limit of every input (decimal bytes, 1 to
/// kMaxInputBytesLimit; default io::ReadLimits::max_bytes, 1 GiB).
inline constexpr const char* kMaxInputBytesVariable = "BMM_MAX_INPUT_BYTES";
inline constexpr std::uint64_t kMaxInputBytesLimit = std::uint64_t{1} << 40;
/// io::ReadLimits with max_bytes from BMM_MAX_INPUT_BYTES if set; throws std::invalid_argument naming
/// the variable for a value that is not a decimal integer in range.
io::ReadLimits input_limits();
/// The file at `path`, or all of standard input for "-" (allowed once per run), within input_limits():
/// a directory, a device or a socket is refused, a FIFO waits at most 10 s for a writer, and no more
/// than the limit is read (io::read_text_file, io::read_text_fd).
Input read_input(const std::string& path);
Bingham read_bingham(const std::string& path);
/// Throws before anything is read if "-" appears more than once among `paths`.
void check_stdin_once(std::initializer_list<std::string> paths);

/// Writes `text` to standard output and flushes; throws std::runtime_error if that fails.
void write_stdout(std::string_view text);
/// format_json of `j`, to standard output.
void print_json(const nlohmann::ordered_json& j);

}  // namespace bmm::cli
