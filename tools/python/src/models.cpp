// The measurement models p_G, p_S (any symmetry group, or a continuous symmetry) and the view
// model, each with measurement_mixture(...); gaussian_noise and the symmetry groups.
#include "arrays.hpp"
#include "bindings.hpp"

#include "bmm/models/measurement_models.hpp"
#include "bmm/models/symmetry_group.hpp"

#include <pybind11/stl.h>

#include <optional>
#include <string>
#include <vector>

namespace bmm::python {
namespace {

Quaternion unit_quaternion(const py::object& q, const std::string& name) {
  const auto a = as_doubles(as_array(q, name), name);
  if (!(a.ndim() == 1 && a.shape(0) == 4)) throw std::invalid_argument(name + ": shape " + shape_of(a) + "; expected (4,)");
  return quaternions<double>(a, 1, name).view()[0];
}

std::vector<double> weights_of(const py::object& alpha, const std::string& name) {
  const auto a = as_doubles(as_array(alpha, name), name);
  if (a.ndim() != 1) throw std::invalid_argument(name + ": shape " + shape_of(a) + "; expected (n,)");
  check_finite(a.data(), static_cast<std::size_t>(a.shape(0)), 1, name);
  return {a.data(), a.data() + a.shape(0)};
}

std::vector<Quaternion> rotations_of(const py::object& rows, const std::string& name) {
  const auto a = as_doubles(as_array(rows, name), name);
  const Rows r = rows_of(a, 4, name);
  const QuaternionArray<double> q = quaternions<double>(a, r.count, name);
  std::vector<Quaternion> out;
  for (std::size_t i = 0; i < r.count; ++i) out.push_back(q.view()[i]);
  return out;
}

py::array_t<double> rows_of_rotations(const std::vector<Quaternion>& g) {
  QuaternionArray<double> a(g.size());
  for (std::size_t i = 0; i < g.size(); ++i) a.mutable_view().set(i, g[i]);
  return to_rows(a.view());
}

GaussianMeasurementModel make_gaussian(double kappa, const py::object& alpha) {
  GaussianModelOptions o;
  o.kappa = kappa;
  if (!alpha.is_none()) {
    const std::vector<double> a = weights_of(alpha, "alpha");
    if (a.size() != 2) throw std::invalid_argument("alpha: " + std::to_string(a.size()) + " weights; expected 2 (noise, outlier)");
    o.alpha = {a[0], a[1]};
  }
  return GaussianMeasurementModel(o);
}

// The group from exactly one of folds, symmetry_group (a name), symmetry_rotations (rows), as bmm fuse.
SymmetricMeasurementModel make_symmetric(double kappa, const py::object& alpha, const py::object& symmetry_axis,
                                         const py::object& folds, const py::object& group_name,
                                         const py::object& second_axis, const py::object& rotations,
                                         const std::string& symmetry) {
  SymmetricModelOptions o;
  o.kappa = kappa;
  const Eigen::Vector3d axis = symmetry_axis.is_none() ? Eigen::Vector3d::UnitZ() : vector3(symmetry_axis, "symmetry_axis");
  const Eigen::Vector3d second =
      second_axis.is_none() ? Eigen::Vector3d::UnitX() : vector3(second_axis, "symmetry_second_axis");
  const int given = !folds.is_none() + !group_name.is_none() + !rotations.is_none();
  if (given > 1) throw std::invalid_argument("folds, symmetry_group and symmetry_rotations exclude each other");
  const bool continuous = symmetry == "continuous";
  if (!continuous && !symmetry.empty())
    throw std::invalid_argument("symmetry: '" + symmetry + "' is not continuous (or empty: a finite group only)");
  if (!rotations.is_none()) {
    o.symmetry_group = rotations_of(rotations, "symmetry_rotations");
    if (const std::string e = check_symmetry_group(o.symmetry_group); !e.empty())
      throw std::invalid_argument("symmetry_rotations: not a rotation group: " + e);
  } else if (!group_name.is_none()) {
    o.symmetry_group = symmetry_group(py::cast<std::string>(group_name), axis, second);
  } else if (!folds.is_none()) {
    o.symmetry_group = rotation_group(axis, py::cast<int>(folds));
  } else {
    o.symmetry_group = continuous ? std::vector<Quaternion>{Quaternion{}} : rotation_group(axis, 4);
  }
  if (continuous) o.continuous_axis = axis;
  o.alpha = alpha.is_none() ? default_symmetric_alpha(o.symmetry_group.size()) : weights_of(alpha, "alpha");
  return SymmetricMeasurementModel(o);
}

ViewClassificationModel make_views(const py::object& directions, double view_kappa) {
  const auto d = as_doubles(as_array(directions, "directions"), "directions");
  const Rows r = rows_of(d, 3, "directions");
  check_finite(d.data(), r.count, 3, "directions");
  ViewModelOptions o;
  for (std::size_t i = 0; i < r.count; ++i) o.directions.emplace_back(d.data()[3 * i], d.data()[3 * i + 1], d.data()[3 * i + 2]);
  o.view_kappa = view_kappa;
  return ViewClassificationModel(o);
}

}  // namespace

void bind_models(py::module_& m) {
  m.def("gaussian_noise", &gaussian_noise, py::arg("kappa"),
        "The Bingham of eq. 15 as a noise distribution: K = kappa (1, 1, 1), mode at the identity");
  m.def(
      "symmetry_group",
      [](const std::string& name, const py::object& main_axis, const py::object& second_axis) {
        return rows_of_rotations(symmetry_group(name, vector3(main_axis, "main_axis"), vector3(second_axis, "second_axis")));
      },
      py::arg("name"), py::arg("main_axis") = py::make_tuple(0, 0, 1), py::arg("second_axis") = py::make_tuple(1, 0, 0),
      "The rotations of C<n>, D<n>, T, O or I in the frame (main axis, second axis) as a (|G|, 4) array, identity first");
  m.def(
      "check_symmetry_group", [](const py::object& rows) { return check_symmetry_group(rotations_of(rows, "rotations")); },
      py::arg("rotations"), "'' if the (|G|, 4) rows form a rotation group (identity first), else what is wrong");
  m.def("default_symmetric_alpha", &default_symmetric_alpha, py::arg("order"),
        "p_S's default weights for a group of order n: 0.45, 0.45 shared by the others, 0.1 uniform");

  py::class_<GaussianMeasurementModel>(m, "GaussianMeasurementModel",
                                       "p_G (eqs. 15-17): z = w o q, w ~ alpha1 B(kappa (1,1,1)) + alpha2 uniform")
      .def(py::init(&make_gaussian), py::arg("kappa") = -60.0, py::arg("alpha") = py::none())
      .def("measurement_mixture", [](const GaussianMeasurementModel& g, const py::object& z) {
        return g.measurement_mixture(unit_quaternion(z, "z"));
      }, py::arg("z"), "p_G(z | q) as a BinghamMixture over q for the measured orientation z (4,)");

  py::class_<SymmetricMeasurementModel>(m, "SymmetricMeasurementModel",
                                        "p_S (III-A): one component per rotation of the object's symmetry group, + uniform.\n"
                                        "The group: folds (C_n about symmetry_axis), symmetry_group (C<n>, D<n>, T, O, I\n"
                                        "in the frame symmetry_axis, symmetry_second_axis) or symmetry_rotations ((|G|, 4),\n"
                                        "identity first); default C4 about z. symmetry='continuous': full rotational\n"
                                        "symmetry about symmetry_axis. alpha: |G| + 1 weights (default_symmetric_alpha).")
      .def(py::init(&make_symmetric), py::arg("kappa") = -60.0, py::arg("alpha") = py::none(),
           py::arg("symmetry_axis") = py::none(), py::arg("folds") = py::none(), py::arg("symmetry_group") = py::none(),
           py::arg("symmetry_second_axis") = py::none(), py::arg("symmetry_rotations") = py::none(),
           py::arg("symmetry") = "")
      .def_property_readonly("symmetry_group",
                             [](const SymmetricMeasurementModel& s) { return rows_of_rotations(s.options().symmetry_group); })
      .def_property_readonly("alpha", [](const SymmetricMeasurementModel& s) { return s.options().alpha; })
      .def("measurement_mixture", [](const SymmetricMeasurementModel& s, const py::object& z) {
        return s.measurement_mixture(unit_quaternion(z, "z"));
      }, py::arg("z"), "p_S(z | q) as a BinghamMixture over q");

  py::class_<ViewClassificationModel>(m, "ViewClassificationModel",
                                      "The view-classification model (III-B): one great-circle component per training\n"
                                      "direction (object frame, object to camera), directions of shape (D, 3)")
      .def(py::init(&make_views), py::arg("directions"), py::arg("view_kappa") = -27.0)
      .def("measurement_mixture", [](const ViewClassificationModel& v, const py::object& camera, const py::object& p) {
        const std::vector<double> probabilities = weights_of(p, "probabilities");
        return v.measurement_mixture(unit_quaternion(camera, "camera"), probabilities);
      }, py::arg("camera"), py::arg("probabilities"),
      "The mixture for one view: the camera orientation (4,) (camera to world) and p(D = d | f), (D,)");
}

}  // namespace bmm::python
