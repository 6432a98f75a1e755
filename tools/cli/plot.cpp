// bmm plot-errors: MAP-error curves over the views (paper Figs. 3-4) as a PNG line plot drawn with
// cairo (figures.hpp), from the CSV `bmm fuse --truth` writes (view,w,x,y,z,error_deg) or from a
// `bmm synth` truth.json (the raw measurement errors, "measurements": [{"view", "error_deg"}, ...]).
#include "common.hpp"
#include "figures.hpp"
#include "limits.hpp"
#include "png.hpp"

#include "bmm/io/text.hpp"

#include <filesystem>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

namespace bmm::cli {
namespace {

struct PlotArgs {
  std::vector<std::string> inputs;
  std::string out;
  std::string title;
  std::string y_label = "MAP error (deg)";
  bool log_y = false;
  bool no_legend = false;
  bool legend_below = false;
  std::string width = "800", height = "500";
};

double number_field(std::string_view text, const std::string& where) {
  const auto parsed = io::parse_double(io::trim(text));
  if (!parsed) throw std::invalid_argument(where + ": " + io::describe_parse_failure(parsed.status, text, "a number"));
  return parsed.value;
}

std::vector<std::string_view> split_commas(std::string_view line) {
  std::vector<std::string_view> fields;
  std::size_t start = 0;
  for (;;) {
    const std::size_t comma = line.find(',', start);
    fields.push_back(line.substr(start, comma == std::string_view::npos ? std::string_view::npos : comma - start));
    if (comma == std::string_view::npos) return fields;
    start = comma + 1;
  }
}

// CSV with a header naming "view" and "error_deg" (other columns ignored), one point per line.
Series read_csv_series(const Input& input) {
  Series s;
  std::string_view text = input.text;
  if (text.substr(0, 3) == "\xEF\xBB\xBF") text.remove_prefix(3);
  std::size_t line_no = 0, view_col = SIZE_MAX, error_col = SIZE_MAX, columns = 0;
  while (!text.empty()) {
    const std::size_t nl = text.find('\n');
    std::string_view line = io::trim(text.substr(0, nl));
    text.remove_prefix(nl == std::string_view::npos ? text.size() : nl + 1);
    ++line_no;
    if (line.empty()) continue;
    // Counted before the split: a line of millions of commas is refused without a field each.
    const io::ReadLimits limits;
    if (const std::size_t n = io::csv_field_count(line); n > limits.max_csv_columns || (columns != 0 && n != columns))
      throw std::invalid_argument(input.source + ":" + std::to_string(line_no) + ": " + std::to_string(n) +
                                  (columns == 0 ? " fields in the header (at most " + std::to_string(limits.max_csv_columns) + ")"
                                                : " fields (expected " + std::to_string(columns) + ", as in the header)"));
    const auto fields = split_commas(line);
    // FILE:LINE as every CSV reader of the library writes it.
    const std::string where = input.source + ":" + std::to_string(line_no);
    if (columns == 0) {
      columns = fields.size();
      for (std::size_t c = 0; c < fields.size(); ++c) {
        if (io::trim(fields[c]) == "view") view_col = c;
        if (io::trim(fields[c]) == "error_deg") error_col = c;
      }
      if (view_col == SIZE_MAX || error_col == SIZE_MAX)
        throw std::invalid_argument(where + ": the header needs columns view and error_deg (as `bmm fuse --truth` "
                                    "writes), got '" + std::string(line.substr(0, 200)) + "'");
      continue;
    }
    if (fields.size() != columns)
      throw std::invalid_argument(where + ": " + std::to_string(fields.size()) + " fields (expected " +
                                  std::to_string(columns) + ", as in the header)");
    s.x.push_back(number_field(fields[view_col], where + ": column \"view\""));
    s.y.push_back(number_field(fields[error_col], where + ": column \"error_deg\""));
  }
  if (s.x.empty()) throw std::invalid_argument(input.source + ": no data lines (expected a header and at least one point)");
  return s;
}

// A `bmm synth` truth.json: its per-view measurement errors.
Series read_truth_series(const Input& input) {
  io::check_json_depth(input.text, input.source);
  const auto j = nlohmann::json::parse(input.text, nullptr, /*allow_exceptions=*/false);
  if (j.is_discarded()) throw std::invalid_argument(input.source + ": not valid JSON");
  if (!j.is_object() || !j.contains("measurements") || !j["measurements"].is_array())
    throw std::invalid_argument(input.source + ": expected a `bmm synth` truth.json with a \"measurements\" array "
                                "(valve, control, filter)");
  Series s;
  for (std::size_t i = 0; i < j["measurements"].size(); ++i) {
    const auto& m = j["measurements"][i];
    if (!m.is_object() || !m.contains("view") || !m["view"].is_number() || !m.contains("error_deg") ||
        !m["error_deg"].is_number())
      throw std::invalid_argument(input.source + ": measurements[" + std::to_string(i) +
                                  "] needs numbers \"view\" and \"error_deg\"");
    s.x.push_back(m["view"].get<double>());
    s.y.push_back(m["error_deg"].get<double>());
  }
  if (s.x.empty()) throw std::invalid_argument(input.source + ": \"measurements\" is empty");
  return s;
}

void run_plot(const PlotArgs& args) {
  if (args.inputs.empty()) throw std::invalid_argument("FILE[:LABEL] is required (at least one curve)");
  require(args.out, "-o OUT.png");
  LinePlotOptions options;
  options.width = static_cast<int>(parse_count(args.width, "--width", kMaxImageSide));
  options.height = static_cast<int>(parse_count(args.height, "--height", kMaxImageSide));
  if (options.width < 1 || options.height < 1)
    throw std::invalid_argument(std::string(options.width < 1 ? "--width" : "--height") + ": 0 pixels (expected 1 to " +
                                std::to_string(kMaxImageSide) + ")");
  check_memory("plot-errors", plot_memory({static_cast<std::uint64_t>(options.width), static_cast<std::uint64_t>(options.height)}));
  check_line_plot_size(options);
  options.log_y = args.log_y;
  options.legend = !args.no_legend;
  options.legend_below = args.legend_below;
  if (args.no_legend && args.legend_below) throw std::invalid_argument("--legend-below and --no-legend exclude each other");
  options.title = args.title;
  options.y_label = args.y_label;
  std::vector<Series> series;
  for (const std::string& spec : args.inputs) {
    // FILE:LABEL, the label after the last ':' (a ':' followed by a '/' belongs to the path).
    std::string path = spec, label;
    if (const auto colon = spec.rfind(':'); colon != std::string::npos && spec.find('/', colon) == std::string::npos) {
      path = spec.substr(0, colon);
      label = spec.substr(colon + 1);
    }
    if (path.empty()) throw std::invalid_argument("'" + spec + "': no file name before the label");
    if (label.empty()) label = path == "-" ? "stdin" : std::filesystem::path(path).stem().string();
    const Input input = read_input(path);
    Series s = input.text.find_first_not_of(" \t\r\n") != std::string::npos && input.text[input.text.find_first_not_of(" \t\r\n")] == '{'
                   ? read_truth_series(input)
                   : read_csv_series(input);
    s.label = label;
    series.push_back(std::move(s));
  }
  const Canvas image = draw_line_plot(series, options);
  write_png(args.out, image);
  nlohmann::ordered_json summary;
  summary["output"] = args.out;
  summary["width"] = image.width();
  summary["height"] = image.height();
  auto curves = nlohmann::ordered_json::array();
  for (const auto& s : series) {
    double sum = 0, peak = 0;
    for (double y : s.y) { sum += y; peak = std::max(peak, y); }
    // The paper's metric: the average (and max) over the last ten views.
    const std::size_t from = s.y.size() > 10 ? s.y.size() - 10 : 0;
    double last_sum = 0, last_max = 0;
    for (std::size_t i = from; i < s.y.size(); ++i) { last_sum += s.y[i]; last_max = std::max(last_max, s.y[i]); }
    curves.push_back({{"label", s.label},
                      {"points", s.y.size()},
                      {"mean_error_deg", sum / static_cast<double>(s.y.size())},
                      {"max_error_deg", peak},
                      {"last10_mean_error_deg", last_sum / static_cast<double>(s.y.size() - from)},
                      {"last10_max_error_deg", last_max}});
  }
  summary["curves"] = std::move(curves);
  print_json(summary);
}

}  // namespace

void add_plot_errors_command(CLI::App& app, Commands& commands) {
  auto args = std::make_shared<PlotArgs>();
  CLI::App* cmd = app.add_subcommand(
      "plot-errors", "PNG line plot of MAP-error curves over the views (paper Figs. 3-4) from `bmm fuse --truth` CSVs");
  cmd->add_option("files", args->inputs,
                  "(at least one) FILE[:LABEL]: a CSV with columns view and error_deg (`bmm fuse --truth` output), "
                  "or a `bmm synth` truth.json (the raw measurement errors); LABEL defaults to the file's stem")
      ->type_name("FILE[:LABEL]");
  cmd->add_option("-o,--output", args->out, "(required) the PNG file, written atomically (nothing on error)")
      ->type_name("OUT.png");
  cmd->add_option("--title", args->title, "title line (default none)")->type_name("TEXT");
  cmd->add_option("--y-label", args->y_label, "y axis label (default \"MAP error (deg)\")")->type_name("TEXT");
  cmd->add_flag("--log-y", args->log_y, "logarithmic y axis (whole decades; errors <= 0 drawn at the bottom)");
  cmd->add_flag("--no-legend", args->no_legend, "leave out the legend (many curves of one kind)");
  cmd->add_flag("--legend-below", args->legend_below,
                "the legend under the plot, not in its top right corner (the image grows by one row per curve)");
  cmd->add_option("--width", args->width, "image width in pixels (default 800, at most 8192)")->type_name("W");
  cmd->add_option("--height", args->height, "image height in pixels (default 500, at most 8192)")->type_name("H");
  cmd->footer("A JSON summary goes to stdout: per curve the mean and max error, and the paper's metric, the mean "
              "and max over the last ten views.");
  commands.push_back({cmd, [args] { run_plot(*args); }});
}

}  // namespace bmm::cli
