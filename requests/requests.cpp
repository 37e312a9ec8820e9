#include "requests/requests.h"

#include <algorithm>
#include <charconv>
#include <cstdio>
#include <map>
#include <set>

#include "lapmesh/arap.h"
#include "lapmesh/error.h"
#include "lapmesh/filters.h"
#include "lapmesh/operators.h"

namespace lapmesh::requests {
namespace {

std::string number(double value) {
  char text[32];
  std::snprintf(text, sizeof text, "%g", value);
  return text;
}

std::string quoted(const Fields& fields, const std::string& value) {
  return fields.is_json() ? "\"" + value + "\"" : "'" + value + "'";
}

// An enumeration by name, through core's parser; its message gains the field's name.
template <class Parse>
auto named(Fields& fields, const char* name, const char* fallback, Parse parse) {
  const std::string value = fields.text(name).value_or(fallback);
  try {
    return parse(value);
  } catch (const ParameterError& e) {
    throw ParameterError(fields.label(name) + ": " + e.what());
  }
}

LaplacianKind laplacian_field(Fields& fields) {
  return named(fields, "laplacian", "cotan",
               [](const std::string& v) { return parse_laplacian_kind(v); });
}

// The mass a request names, as its Laplacian uses it (robust: barycentric for either name).
MassKind mass_field(Fields& fields, LaplacianKind laplacian = LaplacianKind::cotan) {
  return mass_kind_used(laplacian, named(fields, "mass", "voronoi",
                                         [](const std::string& v) { return parse_mass_kind(v); }));
}

template <class T>
T required(const std::optional<T>& value, const Fields& fields, const std::string& what,
           const char* name) {
  if (!value) throw ParameterError(what + " needs " + fields.label(name));
  return *value;
}

// One of `names` (listed in the message), or ParameterError.
int choice(Fields& fields, const char* name, const std::optional<std::string>& fallback,
           const std::vector<std::string>& names, const std::string& what) {
  std::string list;
  for (const std::string& n : names) list += (list.empty() ? "" : ", ") + n;
  const auto value = fields.text(name);
  if (!value && !fallback)
    throw ParameterError(what + " needs " + fields.label(name) + ": one of " + list);
  const std::string given = value.value_or(*fallback);
  const auto found = std::find(names.begin(), names.end(), given);
  if (found == names.end())
    throw ParameterError(fields.label(name) + " must be one of " + list + "; got " +
                         quoted(fields, given));
  return static_cast<int>(found - names.begin());
}

// Vertex ids must name vertices of the mesh.
void check_ids(const Fields& fields, const char* name, const std::vector<int>& ids,
               const Limits& limits) {
  for (int v : ids)
    if (v < 0 || v >= limits.vertices)
      throw ParameterError(fields.label(name) + ": vertex " + std::to_string(v) +
                           " does not exist (the mesh has " + std::to_string(limits.vertices) +
                           " vertices)");
}

const std::vector<std::string> kFilterTypes = {
    "lowpass", "bandreject", "transfer", "heat", "laplacian_explicit", "laplacian_implicit",
    "taubin"};

// What each filter type takes besides "type".
const std::set<std::string>& filter_fields(FilterType type) {
  static const std::map<FilterType, std::set<std::string>> fields = {
      {FilterType::lowpass, {"laplacian", "mass", "k"}},
      {FilterType::bandreject, {"laplacian", "mass", "frequencies"}},
      {FilterType::transfer, {"laplacian", "mass", "gains"}},
      {FilterType::heat, {"laplacian", "mass", "t"}},
      {FilterType::laplacian_explicit, {"weights", "iterations", "lambda"}},
      {FilterType::laplacian_implicit, {"weights", "iterations", "t", "mass"}},
      {FilterType::taubin, {"weights", "iterations", "lambda", "mu"}},
  };
  return fields.at(type);
}

const std::vector<std::string> kEditMethods = {"laplacian", "arap", "stretch"};

}  // namespace

// ---- spectrum -----------------------------------------------------------------------------------

// ---- weld ---------------------------------------------------------------------------------------

WeldOptions parse_weld(std::string_view text, std::string_view what) {
  if (text == "exact") return {};
  if (text == "off") return {WeldOptions::Mode::off, 0.0};
  double tolerance = 0;
  try {
    tolerance = parse_double(text, what);
  } catch (const ParameterError&) {
    throw ParameterError(std::string(what) +
                         " must be \"exact\", \"off\" or a tolerance relative to the bounding-box "
                         "diagonal (a number from 0 to 0.01), got '" +
                         std::string(text.substr(0, 40)) + "'");
  }
  if (tolerance < 0 || tolerance > kMaxWeldTolerance)
    throw ParameterError(std::string(what) + " must be a tolerance from 0 to 0.01 of the " +
                         "bounding-box diagonal, got " + std::string(text.substr(0, 40)));
  if (tolerance == 0) return {};
  return {WeldOptions::Mode::tolerance, tolerance};
}

std::string weld_text(const WeldOptions& weld) {
  switch (weld.mode) {
    case WeldOptions::Mode::off:
      return "off";
    case WeldOptions::Mode::exact:
      return "exact";
    case WeldOptions::Mode::tolerance:
      break;
  }
  char text[32];  // the shortest text that reads back as the same double
  const auto end = std::to_chars(text, text + sizeof text, weld.tolerance).ptr;
  return std::string(text, end);
}

SpectrumSpec parse_spectrum(Fields& fields, const Limits& limits) {
  fields.only({"laplacian", "mass", "k"}, "a spectrum request");
  SpectrumSpec spec;
  spec.laplacian = laplacian_field(fields);
  spec.mass = mass_field(fields, spec.laplacian);
  spec.k = fields.integer("k").value_or(spec.k);
  if (spec.k < 1 && limits.largest_k() == Limits{}.largest_k())  // no mesh to bound it yet
    throw ParameterError(fields.label("k") + " must be at least 1, got " + std::to_string(spec.k));
  const int largest = limits.largest_k();
  if (spec.k < 1 || spec.k > largest)
    throw ParameterError(
        fields.label("k") + " must be between 1 and " + std::to_string(largest) + " (this mesh's " +
        std::to_string(limits.vertices) + " vertices allow at most " +
        std::to_string(limits.eigenpairs_for_mesh()) + " eigenpairs" +
        (limits.max_k == Limits{}.max_k ? std::string()
                                        : "; --max-k " + std::to_string(limits.max_k)) +
        "), got " + std::to_string(spec.k));
  return spec;
}

std::string cluster_note(int k, int pairs) {
  return "k = " + std::to_string(k) +
         " cut a cluster of equal eigenvalues: " + std::to_string(pairs) + " pairs returned";
}

// ---- filter -------------------------------------------------------------------------------------

const char* to_string(FilterType type) { return kFilterTypes[static_cast<int>(type)].c_str(); }

bool is_spectral(FilterType type) {
  return type == FilterType::lowpass || type == FilterType::bandreject ||
         type == FilterType::transfer || type == FilterType::heat;
}

FilterSpec parse_filter(Fields& fields, const Limits& limits) {
  FilterSpec spec;
  spec.type =
      static_cast<FilterType>(choice(fields, "type", std::nullopt, kFilterTypes, "a filter"));
  const std::string what = std::string("a ") + to_string(spec.type) + " filter";
  fields.only(
      [&] {
        std::set<std::string> takes = filter_fields(spec.type);
        takes.insert("type");
        return takes;
      }(),
      what);
  const int largest = std::max(limits.largest_k(), 0);
  if (is_spectral(spec.type)) {
    spec.laplacian = laplacian_field(fields);
    spec.mass = mass_field(fields, spec.laplacian);
  }
  switch (spec.type) {
    case FilterType::lowpass:
      spec.k = required(fields.integer("k"), fields, what, "k");
      if (spec.k < 1)
        throw ParameterError(fields.label("k") +
                             " (the frequencies kept) must be at least 1, got " +
                             std::to_string(spec.k));
      break;
    case FilterType::bandreject:
      spec.frequencies =
          required(fields.integers("frequencies", largest), fields, what, "frequencies");
      for (int i : spec.frequencies)
        if (i < 0)
          throw ParameterError(fields.label("frequencies") + ": frequency " + std::to_string(i) +
                               " is negative");
      break;
    case FilterType::transfer:
      spec.gains = required(fields.numbers("gains", largest), fields, what, "gains");
      break;
    case FilterType::heat:
      spec.t = required(fields.number("t"), fields, what, "t");
      if (*spec.t < 0)
        throw ParameterError(fields.label("t") + " must be a finite number >= 0, got " +
                             number(*spec.t));
      break;
    case FilterType::laplacian_explicit:
    case FilterType::laplacian_implicit:
    case FilterType::taubin: {
      spec.weights = named(fields, "weights", "uniform",
                           [](const std::string& v) { return parse_smoothing_weights(v); });
      spec.iterations = fields.integer("iterations").value_or(spec.iterations);
      if (spec.iterations < 1 || spec.iterations > 10000)
        throw ParameterError(fields.label("iterations") + " must be between 1 and 10000, got " +
                             std::to_string(spec.iterations));
      if (spec.type == FilterType::laplacian_implicit) {
        spec.t = fields.number("t");
        if (spec.t && *spec.t < 0)
          throw ParameterError(fields.label("t") + " must be a finite number >= 0, got " +
                               number(*spec.t));
        spec.mass = mass_field(fields);
        break;
      }
      spec.lambda = fields.number("lambda").value_or(spec.lambda);
      if (!(spec.lambda > 0 && spec.lambda <= 1))
        throw ParameterError(fields.label("lambda") + " must be in (0, 1], got " +
                             number(spec.lambda));
      if (spec.type == FilterType::taubin) {
        spec.mu = fields.number("mu").value_or(spec.mu);
        if (!(spec.mu >= -1 && spec.mu < -spec.lambda))
          throw ParameterError(fields.label("mu") + " must be in [-1, -lambda) = [-1, " +
                               number(-spec.lambda) + "), got " + number(spec.mu));
      }
      break;
    }
  }
  return spec;
}

int pairs_needed(const FilterSpec& spec) {
  switch (spec.type) {
    case FilterType::lowpass:
      return spec.k;
    case FilterType::bandreject:
      return spec.frequencies.empty()
                 ? 1
                 : *std::max_element(spec.frequencies.begin(), spec.frequencies.end()) + 1;
    case FilterType::transfer:
      return std::max(static_cast<int>(spec.gains.size()), 1);
    default:
      return 0;
  }
}

Eigen::MatrixX3d apply_spectral_filter(const FilterSpec& spec, const Eigenbasis& basis,
                                       const Eigen::MatrixX3d& coefficients,
                                       const Eigen::MatrixX3d& positions) {
  if (pairs_needed(spec) > basis.size())
    throw ParameterError(std::string("the basis has ") + std::to_string(basis.size()) +
                         " eigenpairs but a " + to_string(spec.type) + " filter needs " +
                         std::to_string(pairs_needed(spec)));
  Eigen::VectorXd gains;
  switch (spec.type) {
    case FilterType::lowpass:
      return lowpass_filter(basis, coefficients, spec.k);
    case FilterType::bandreject:
      gains = bandreject_gains(basis.size(), spec.frequencies);
      break;
    case FilterType::transfer:
      gains = Eigen::Map<const Eigen::VectorXd>(spec.gains.data(),
                                                static_cast<Eigen::Index>(spec.gains.size()));
      break;
    case FilterType::heat:
      gains = heat_gains(basis.eigenvalues, spec.t.value_or(0.0));
      break;
    default:
      throw ParameterError(std::string(to_string(spec.type)) + " is not a spectral filter");
  }
  return transfer_filter(basis, positions, coefficients, gains);
}

Eigen::MatrixX3d apply_smoothing(const FilterSpec& spec, const Mesh& mesh,
                                 const std::atomic<bool>* cancel) {
  switch (spec.type) {
    case FilterType::laplacian_explicit:
      return explicit_smoothing(mesh, spec.weights, spec.lambda, spec.iterations, cancel);
    case FilterType::taubin:
      return taubin_smoothing(mesh, spec.weights, spec.lambda, spec.mu, spec.iterations, cancel);
    case FilterType::laplacian_implicit:
      return implicit_smoothing(mesh, spec.weights,
                                spec.t.value_or(default_implicit_time_step(mesh, spec.weights)),
                                spec.iterations, spec.mass, cancel);
    default:
      throw ParameterError(std::string(to_string(spec.type)) + " is not a smoothing filter");
  }
}

// ---- roi ----------------------------------------------------------------------------------------

RoiBall parse_roi(Fields& fields, const Limits& limits) {
  fields.only({"center", "radius"}, "an ROI");
  const auto center = fields.integer("center");
  const auto radius = fields.number("radius");
  if (!center || !radius)
    throw ParameterError("an ROI needs " + fields.label("center") + " and " +
                         fields.label("radius"));
  if (*center < 0 || *center >= limits.vertices)
    throw ParameterError(fields.label("center") + " must be a vertex id in [0, " +
                         std::to_string(limits.vertices) + "), got " + std::to_string(*center));
  if (*radius < 0)
    throw ParameterError(fields.label("radius") + " must be a finite number >= 0, got " +
                         number(*radius));
  return {*center, *radius};
}

std::vector<int> apply_roi(const RoiBall& ball, const Mesh& mesh) {
  return vertices_within_distance(mesh, ball.center, ball.radius);
}

// ---- edit ---------------------------------------------------------------------------------------

const char* to_string(EditMethod method) { return kEditMethods[static_cast<int>(method)].c_str(); }

EditSpec parse_edit(Fields& fields, const Limits& limits) {
  EditSpec spec;
  spec.method =
      static_cast<EditMethod>(choice(fields, "method", "laplacian", kEditMethods, "an edit"));
  const std::string what = std::string(spec.method == EditMethod::arap ? "an " : "a ") +
                           to_string(spec.method) + " edit";
  std::set<std::string> takes = {"method", "laplacian"};
  if (spec.method == EditMethod::stretch)
    takes.insert({"axis", "rate"});
  else
    takes.insert({"roi", "anchors", "handles"});
  if (spec.method == EditMethod::arap) takes.insert("iterations");
  if (fields.is_json()) takes.insert({"answer", "drag"});
  fields.only(takes, what);

  spec.laplacian = laplacian_field(fields);
  if (spec.method == EditMethod::arap && spec.laplacian != LaplacianKind::cotan)
    throw ParameterError("ARAP uses cotangent weights: " + fields.label("laplacian") + " " +
                         to_string(spec.laplacian) + " is for the laplacian method");
  if (fields.is_json()) {
    spec.roi_answer = choice(fields, "answer", "all", {"all", "roi"}, what) == 1;
    if (const auto drag = fields.text("drag")) {
      if (drag->empty() || drag->size() > 64 ||
          !std::all_of(drag->begin(), drag->end(), [](char c) { return c >= 0x20 && c <= 0x7e; }))
        throw ParameterError(fields.label("drag") +
                             " must be a string of 1 to 64 printable ASCII characters");
      spec.drag = *drag;
    }
  }
  if (spec.method == EditMethod::stretch) {
    spec.axis = choice(fields, "axis", "y", {"x", "y", "z"}, what);
    spec.rate = fields.number("rate").value_or(spec.rate);
    return spec;
  }
  if (spec.method == EditMethod::arap) {
    spec.iterations = fields.integer("iterations").value_or(spec.iterations);
    if (spec.iterations < 1)
      throw ParameterError(fields.label("iterations") + " must be at least 1, got " +
                           std::to_string(spec.iterations));
  }
  const bool ball = fields.is_object("roi");
  if (!fields.is_json() && ball && fields.has("roi"))  // the command line can say both
    throw ParameterError("give " + fields.label("roi") + " or " + fields.label("roi") +
                         "-center with " + fields.label("roi") + "-radius, not both");
  if (ball) {
    spec.roi_ball = parse_roi(*fields.object("roi"), limits);
  } else if (auto ids = fields.integers("roi", limits.vertices)) {
    spec.roi = std::move(*ids);
    check_ids(fields, "roi", spec.roi, limits);
  } else {
    throw ParameterError(what + " needs " + fields.label("roi") +
                         (fields.is_json()
                              ? " (ids, or {\"center\", \"radius\"})"
                              : " (I,J,... or @FILE, or --roi-center V --roi-radius R)"));
  }
  spec.anchors = fields.integers("anchors", limits.vertices).value_or(std::vector<int>{});
  check_ids(fields, "anchors", spec.anchors, limits);
  auto handles = fields.handles("handles", limits.vertices);
  if (!handles || handles->empty())
    throw ParameterError(what + " needs at least one handle: " +
                         (fields.is_json()
                              ? "\"handles\": [{\"vertex\": i, \"position\": [x, y, z]}, ...]"
                              : "--handle V:X,Y,Z"));
  spec.handles = std::move(*handles);
  return spec;
}

EditProblem edit_problem(const EditSpec& spec, const Mesh& mesh) {
  EditProblem problem;
  if (spec.method == EditMethod::stretch) {
    StretchSetup setup = stretch_setup(mesh, spec.axis, spec.rate);
    problem.region = std::move(setup.region);
    problem.targets = setup.handle_targets;
    return problem;
  }
  problem.region.roi = spec.roi_ball ? apply_roi(*spec.roi_ball, mesh) : spec.roi;
  problem.region.anchors = spec.anchors;
  problem.targets.resize(static_cast<Eigen::Index>(spec.handles.size()), 3);
  for (std::size_t i = 0; i < spec.handles.size(); ++i) {
    problem.region.handles.push_back(spec.handles[i].vertex);
    problem.targets.row(static_cast<Eigen::Index>(i)) = spec.handles[i].position;
  }
  return problem;
}

namespace {
std::variant<LaplacianEditor, ArapEditor> make_editor(const EditSpec& spec, const Mesh& mesh,
                                                      const EditRegion& region) {
  if (spec.method == EditMethod::arap) return ArapEditor(mesh, region);
  return LaplacianEditor(mesh, spec.laplacian, region);
}
}  // namespace

EditSession::EditSession(const EditSpec& spec, const Mesh& mesh, const EditRegion& region)
    : editor_(make_editor(spec, mesh, region)) {}

EditOutcome EditSession::solve(const EditSpec& spec, const Eigen::MatrixX3d& targets,
                               const std::atomic<bool>* cancel, ArapWarmStart* warm) const {
  EditOutcome outcome;
  outcome.free_vertices = free_vertex_count();
  if (const auto* linear = std::get_if<LaplacianEditor>(&editor_)) {
    outcome.positions = linear->solve(targets);
    return outcome;
  }
  ArapOptions options;
  options.max_iterations = spec.iterations;
  options.cancel = cancel;
  ArapResult result = std::get<ArapEditor>(editor_).solve(targets, options, warm);
  outcome.positions = std::move(result.positions);
  outcome.iterations = result.iterations;
  outcome.converged = result.converged;
  outcome.energies = std::move(result.energies);
  return outcome;
}

std::size_t EditSession::memory_bytes() const {
  return sizeof(EditSession) +
         std::visit([](const auto& editor) { return editor.memory_bytes(); }, editor_);
}

int EditSession::free_vertex_count() const {
  return std::visit([](const auto& editor) { return editor.free_vertex_count(); }, editor_);
}

EditOutcome apply_edit(const EditSpec& spec, const Mesh& mesh, const std::atomic<bool>* cancel) {
  const EditProblem problem = edit_problem(spec, mesh);
  return EditSession(spec, mesh, problem.region).solve(spec, problem.targets, cancel);
}

Eigenbasis apply_spectrum(const SpectrumSpec& spec, const Mesh& mesh, SpectrumOptions options,
                          SpectrumTimings* timings) {
  options.k = spec.k;
  return compute_eigenbasis(mesh, spec.laplacian, spec.mass, options, timings);
}

Eigenbasis apply_spectrum(const SpectrumSpec& spec, const LaplaceOperators& operators,
                          SpectrumOptions options, SpectrumTimings* timings) {
  options.k = spec.k;
  return compute_eigenbasis(operators, spec.laplacian, spec.mass, options, timings);
}

}  // namespace lapmesh::requests
