// bmm._fuse, behind bmm.fuse (bmm/_fuse.py): bmm fuse's own run loop (tools/cli/fuse_run.hpp) with
// the flags given as strings, so the setup is checked by the same code and every estimate has the
// command's bits. The run releases the GIL; its estimates are collected in C++.
#include "arrays.hpp"
#include "bindings.hpp"

#include "fuse_run.hpp"

#include <pybind11/stl.h>

#include <cmath>
#include <limits>
#include <new>
#include <optional>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

namespace bmm::python {
namespace {

using cli::fuse::format17;
using cli::fuse::FuseArgs;

/// The options of bmm.fuse, named as bmm fuse's flags with '-' -> '_'.
struct Flag {
  const char* name;
  std::string FuseArgs::*field;
};
constexpr Flag kFlags[] = {
    {"filter", &FuseArgs::filter},
    {"model", &FuseArgs::model},
    {"kappa", &FuseArgs::kappa},
    {"alpha", &FuseArgs::alpha},
    {"particles", &FuseArgs::particles},
    {"nmax", &FuseArgs::nmax},
    {"grid", &FuseArgs::grid},
    {"symmetry_axis", &FuseArgs::symmetry_axis},
    {"folds", &FuseArgs::folds},
    {"symmetry_group", &FuseArgs::symmetry_group},
    {"symmetry_second_axis", &FuseArgs::symmetry_second_axis},
    {"symmetry_rotations", &FuseArgs::symmetry_rotations},
    {"symmetry", &FuseArgs::symmetry},
    {"directions", &FuseArgs::directions},
    {"view_kappa", &FuseArgs::view_kappa},
    {"truth", &FuseArgs::truth},
    {"truth_file", &FuseArgs::truth_file},
    {"process_kappa", &FuseArgs::process_kappa},
    {"seed", &FuseArgs::seed},
    {"threads", &FuseArgs::threads},
};

FuseArgs fuse_args(const std::string& sequence, const std::vector<std::pair<std::string, std::string>>& options) {
  FuseArgs args;
  args.sequence = sequence;
  for (const auto& [name, value] : options) {
    const Flag* flag = nullptr;
    for (const Flag& f : kFlags)
      if (name == f.name) flag = &f;
    if (!flag) {
      std::string flag_name = name;
      for (char& c : flag_name)
        if (c == '_') c = '-';
      throw py::type_error("fuse() got an unexpected keyword argument '" + name + "' (bmm fuse has no --" + flag_name +
                           ")");
    }
    args.*(flag->field) = value;
  }
  return args;
}

/// A (V, C) array as the CSV the command reads: `header`, then one row per view, the view column an
/// integer, the others with 17 significant digits (they parse back to the same doubles).
std::string sequence_csv(const py::object& array, const std::string& header, std::size_t columns) {
  const auto a = as_doubles(as_array(array, "sequence"), "sequence");
  if (a.ndim() != 2 || static_cast<std::size_t>(a.shape(1)) != columns)
    throw std::invalid_argument("sequence: shape " + shape_of(a) + "; expected (V, " + std::to_string(columns) +
                                ") for the columns " + header);
  const std::size_t rows = static_cast<std::size_t>(a.shape(0));
  const double* d = a.data();
  std::string text = header + "\n";
  for (std::size_t i = 0; i < rows; ++i) {
    const double view = d[i * columns];
    if (!(view >= 0 && view <= 9007199254740992.0 && std::floor(view) == view))
      throw std::invalid_argument("sequence: row " + std::to_string(i) + ": view " + format17(view) +
                                  " is not a non-negative integer (at most 2^53)");
    text += std::to_string(static_cast<std::uint64_t>(view));
    for (std::size_t j = 1; j < columns; ++j) {
      text += ',';
      text += format17(d[i * columns + j]);
    }
    text += '\n';
  }
  return text;
}

/// Collects the run's output.
class Collector final : public cli::fuse::FuseSink {
 public:
  void note(const std::string& text) override { notes.push_back(text); }
  void begin(bool with_truth) override { truth = with_truth; }
  void estimate(std::uint64_t view, cli::fuse::ViewEstimate&& out, const std::optional<Quaternion>& t) override {
    views.push_back(view);
    maps.push_back(out.q);
    log_density.push_back(out.log_density.is_null() ? std::numeric_limits<double>::quiet_NaN()
                                                     : out.log_density.get<double>());
    if (t) error_deg.push_back(angular_distance_deg(out.q, *t));
    summaries.push_back(out.summary.dump());
  }

  std::vector<std::string> notes;
  bool truth = false;
  std::vector<std::uint64_t> views;
  std::vector<Quaternion> maps;
  std::vector<double> log_density, error_deg;
  std::vector<std::string> summaries;
};

py::array_t<double> vector_array(const std::vector<double>& v) {
  py::array_t<double> out(static_cast<py::ssize_t>(v.size()));
  std::copy(v.begin(), v.end(), out.mutable_data());
  return out;
}

// -> (notes, views, maps, log_density, error_deg or None, summaries, error or None)
py::tuple fuse_py(const std::string& sequence, const std::vector<std::pair<std::string, std::string>>& options,
                  const py::object& array, const std::string& header, std::size_t columns) {
  const FuseArgs args = fuse_args(sequence, options);
  Collector c;
  std::optional<std::string> error;
  std::optional<std::string> text;
  try {
    if (!array.is_none()) text = sequence_csv(array, header, columns);
  } catch (const std::invalid_argument& e) {
    error = e.what();
  }
  if (!error) {
    py::gil_scoped_release release;
    try {
      cli::fuse::run_fuse(args, c, text);
    } catch (const std::bad_alloc&) {
      throw;
    } catch (const std::length_error&) {
      throw;
    } catch (const std::exception& e) {
      error = e.what();  // the estimates before it are returned with it
    }
  }
  py::array_t<std::uint64_t> views(static_cast<py::ssize_t>(c.views.size()));
  std::copy(c.views.begin(), c.views.end(), views.mutable_data());
  py::array_t<double> maps({static_cast<py::ssize_t>(c.maps.size()), py::ssize_t{4}});
  double* m = maps.mutable_data();
  for (const Quaternion& q : c.maps) {
    *m++ = q.w;
    *m++ = q.x;
    *m++ = q.y;
    *m++ = q.z;
  }
  py::object errors = c.truth ? py::object(vector_array(c.error_deg)) : py::object(py::none());
  py::object err = error ? py::object(py::str(*error)) : py::object(py::none());
  return py::make_tuple(c.notes, views, maps, vector_array(c.log_density), errors, c.summaries, err);
}

}  // namespace

void bind_fuse(py::module_& m) {
  m.def("_fuse", &fuse_py, py::arg("sequence"), py::arg("options"), py::arg("array"), py::arg("header"),
        py::arg("columns"), "bmm fuse's run (use bmm.fuse)");
}

}  // namespace bmm::python
