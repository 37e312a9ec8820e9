#include "requests/requests.h"

#include <algorithm>
#include <bit>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <limits>
#include <set>
#include <unordered_set>
#include <utility>
#include <variant>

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

// Vertex ids must name vertices of the mesh.
void check_ids(const Fields& fields, const char* name, const std::vector<int>& ids,
               const Limits& limits) {
  for (int v : ids)
    if (v < 0 || v >= limits.vertices)
      throw ParameterError(fields.label(name) + ": vertex " + std::to_string(v) +
                           " does not exist (the mesh has " + std::to_string(limits.vertices) +
                           " vertices)");
}

// The filter types in the order of the alternatives of SpectralFilter::type, then of
// Smoothing::type; and what each takes besides "type", in the same order.
template <class... Types>
std::vector<std::string> names_of() {
  return {Types::kName...};
}
const std::vector<std::string> kFilterTypes =
    names_of<Lowpass, Bandreject, Transfer, Heat, LaplacianExplicit, LaplacianImplicit, Taubin>();
constexpr int kSpectralTypes = std::variant_size_v<decltype(SpectralFilter::type)>;
const std::set<std::string> kFilterFields[] = {
    {"laplacian", "mass", "basis_precision", "k"},
    {"laplacian", "mass", "basis_precision", "frequencies"},
    {"laplacian", "mass", "basis_precision", "gains"},
    {"laplacian", "mass", "basis_precision", "t"},
    {"weights", "iterations", "lambda"},
    {"weights", "iterations", "t", "mass"},
    {"weights", "iterations", "lambda", "mu"},
};

// A std::visit over one lambda per alternative.
template <class... Cases>
struct Overloaded : Cases... {
  using Cases::operator()...;
};
template <class... Cases>
Overloaded(Cases...) -> Overloaded<Cases...>;

double time_step(Fields& fields, double t) {
  if (t < 0)
    throw ParameterError(fields.label("t") + " must be a finite number >= 0, got " + number(t));
  return t;
}

template <class Variant, std::size_t... I>
Variant alternative(std::size_t index, std::index_sequence<I...>) {
  const Variant alternatives[] = {Variant(std::in_place_index<I>)...};
  return alternatives[index];
}
// Alternative `index` of a variant, default-constructed.
template <class Variant>
Variant alternative(std::size_t index) {
  return alternative<Variant>(index, std::make_index_sequence<std::variant_size_v<Variant>>{});
}

SpectralFilter parse_spectral(Fields& fields, int type, const std::string& what, int largest) {
  SpectralFilter spec;
  spec.laplacian = laplacian_field(fields);
  spec.mass = mass_field(fields, spec.laplacian);
  spec.basis_precision = basis_precision_field(fields);
  spec.type = alternative<decltype(spec.type)>(type);
  std::visit(Overloaded{
                 [&](Lowpass& f) {
                   f.k = required(fields.integer("k"), fields, what, "k");
                   if (f.k < 1)
                     throw ParameterError(fields.label("k") +
                                          " (the frequencies kept) must be at least 1, got " +
                                          std::to_string(f.k));
                 },
                 [&](Bandreject& f) {
                   f.frequencies = required(fields.integers("frequencies", largest), fields, what,
                                            "frequencies");
                   for (int i : f.frequencies)
                     if (i < 0)
                       throw ParameterError(fields.label("frequencies") + ": frequency " +
                                            std::to_string(i) + " is negative");
                 },
                 [&](Transfer& f) {
                   f.gains = required(fields.numbers("gains", largest), fields, what, "gains");
                 },
                 [&](Heat& f) {
                   f.t = time_step(fields, required(fields.number("t"), fields, what, "t"));
                 },
             },
             spec.type);
  return spec;
}

Smoothing parse_smoothing(Fields& fields, int type) {
  Smoothing spec;
  spec.weights = named(fields, "weights", "uniform",
                       [](const std::string& v) { return parse_smoothing_weights(v); });
  spec.iterations = fields.integer("iterations").value_or(spec.iterations);
  if (spec.iterations < 1 || spec.iterations > 10000)
    throw ParameterError(fields.label("iterations") + " must be between 1 and 10000, got " +
                         std::to_string(spec.iterations));
  const auto lambda = [&fields](double fallback) {
    const double value = fields.number("lambda").value_or(fallback);
    if (!(value > 0 && value <= 1))
      throw ParameterError(fields.label("lambda") + " must be in (0, 1], got " + number(value));
    return value;
  };
  spec.type = alternative<decltype(spec.type)>(type - kSpectralTypes);
  std::visit(Overloaded{
                 [&](LaplacianExplicit& f) { f.lambda = lambda(f.lambda); },
                 [&](LaplacianImplicit& f) {
                   if (const auto t = fields.number("t")) f.t = time_step(fields, *t);
                   f.mass = mass_field(fields);
                 },
                 [&](Taubin& f) {
                   f.lambda = lambda(f.lambda);
                   f.mu = fields.number("mu").value_or(f.mu);
                   if (!(f.mu >= -1 && f.mu < -f.lambda))
                     throw ParameterError(fields.label("mu") + " must be in [-1, -lambda) = [-1, " +
                                          number(-f.lambda) + "), got " + number(f.mu));
                 },
             },
             spec.type);
  return spec;
}

const std::vector<std::string> kEditMethods = {"laplacian", "arap", "stretch"};

}  // namespace

// ---- spectrum -----------------------------------------------------------------------------------

// ---- positions ----------------------------------------------------------------------------------

namespace {
// Every coordinate finite and within kMaxCoordinate.
void check_positions(const Eigen::MatrixX3d& positions, const std::string& what) {
  for (Eigen::Index v = 0; v < positions.rows(); ++v)
    for (int c = 0; c < 3; ++c)
      if (!(std::abs(positions(v, c)) <= kMaxCoordinate))
        throw ParameterError(what + ": coordinate " + std::to_string(c) + " of vertex " +
                             std::to_string(v) + " is " + number(positions(v, c)) +
                             "; each must be a finite number of magnitude at most 1e15");
}

void check_position_count(std::size_t count, const Limits& limits, const std::string& what) {
  const std::size_t expected = 3 * static_cast<std::size_t>(limits.vertices);
  if (count != expected)
    throw ParameterError(what + " must hold 3 numbers (x, y, z) for each of the mesh's " +
                         std::to_string(limits.vertices) + " vertices, " +
                         std::to_string(expected) + " in all; got " + std::to_string(count));
}
}  // namespace

std::optional<Eigen::MatrixX3d> parse_positions(Fields& fields, const Limits& limits) {
  if (!fields.has("positions")) return std::nullopt;
  const std::string what = fields.label("positions");
  // A longer list is refused by its length, before it is built.
  const int most =
      static_cast<int>(std::min<long long>(3LL * limits.vertices, std::numeric_limits<int>::max()));
  const auto values = fields.numbers("positions", most);
  check_position_count(values->size(), limits, what);
  Eigen::MatrixX3d positions(limits.vertices, 3);
  for (int v = 0; v < limits.vertices; ++v)
    for (int c = 0; c < 3; ++c) positions(v, c) = (*values)[3 * v + c];
  check_positions(positions, what);
  return positions;
}

Eigen::MatrixX3d positions_from_float32(std::string_view bytes, const Limits& limits,
                                        const std::string& what) {
  if (bytes.size() % 4 != 0)
    throw ParameterError(what + " must be float32 values (4 bytes each), got " +
                         std::to_string(bytes.size()) + " bytes");
  check_position_count(bytes.size() / 4, limits, what);
  Eigen::MatrixX3d positions(limits.vertices, 3);
  for (int v = 0; v < limits.vertices; ++v)
    for (int c = 0; c < 3; ++c) {
      std::uint32_t bits = 0;
      for (int b = 0; b < 4; ++b)
        bits |= std::uint32_t{static_cast<unsigned char>(bytes[4 * (3 * v + c) + b])} << (8 * b);
      positions(v, c) = std::bit_cast<float>(bits);
    }
  check_positions(positions, what);
  return positions;
}

std::optional<std::string> parse_base(Fields& fields) {
  auto base = fields.text("base");
  if (!base) return std::nullopt;
  const bool hex = base->size() == 32 && std::all_of(base->begin(), base->end(), [](char c) {
                     return (c >= '0' && c <= '9') || (c >= 'a' && c <= 'f');
                   });
  if (!hex)
    throw ParameterError(fields.label("base") +
                         " must be the id of a result the server answered (32 hex digits, its "
                         "X-Result-Id header), got " +
                         fields.quote(base->substr(0, 40)));
  if (fields.has("positions"))
    throw ParameterError("the start shape is given twice, as " + fields.label("base") + " and as " +
                         fields.label("positions") + ": send one");
  return base;
}

PositionsEncoding parse_positions_encoding(Fields& fields) {
  return static_cast<PositionsEncoding>(choice(fields, "encoding", "float32",
                                               {"float32", "quantized", "quantized_normals"},
                                               "a filter or an edit"));
}

// ---- weld ---------------------------------------------------------------------------------------

BasisPrecision parse_basis_precision(std::string_view text, std::string_view what) {
  if (text == "float64") return BasisPrecision::float64;
  if (text == "float32") return BasisPrecision::float32;
  throw ParameterError(std::string(what) + " must be \"float64\" or \"float32\", got '" +
                       std::string(text.substr(0, 40)) + "'");
}

BasisPrecision basis_precision_field(Fields& fields) {
  const auto text = fields.text("basis_precision");
  return text ? parse_basis_precision(*text, fields.label("basis_precision"))
              : BasisPrecision::float64;
}

const char* to_string(BasisPrecision precision) {
  return precision == BasisPrecision::float32 ? "float32" : "float64";
}

std::string precision_note(BasisPrecision precision) {
  return precision == BasisPrecision::float64
             ? std::string()
             : std::string(" (basis_precision ") + to_string(precision) + ")";
}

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
  fields.only({"laplacian", "mass", "k", "basis_precision"}, "a spectrum request");
  SpectrumSpec spec;
  spec.laplacian = laplacian_field(fields);
  spec.mass = mass_field(fields, spec.laplacian);
  spec.basis_precision = basis_precision_field(fields);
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

FilterSpec parse_filter(Fields& fields, const Limits& limits) {
  const int type = choice(fields, "type", std::nullopt, kFilterTypes, "a filter");
  const std::string what = "a " + kFilterTypes[type] + " filter";
  std::set<std::string> takes = kFilterFields[type];
  takes.insert("type");
  fields.only(takes, what);
  if (type < kSpectralTypes)
    return parse_spectral(fields, type, what, std::max(limits.largest_k(), 0));
  return parse_smoothing(fields, type);
}

const char* type_name(const FilterSpec& spec) {
  return std::visit(
      [](const auto& group) {
        return std::visit([](const auto& type) { return type.kName; }, group.type);
      },
      spec);
}

int pairs_needed(const SpectralFilter& spec) {
  return std::visit(
      Overloaded{
          [](const Lowpass& f) { return f.k; },
          [](const Bandreject& f) {
            return f.frequencies.empty()
                       ? 1
                       : *std::max_element(f.frequencies.begin(), f.frequencies.end()) + 1;
          },
          [](const Transfer& f) { return std::max(static_cast<int>(f.gains.size()), 1); },
          [](const Heat&) { return 1; },
      },
      spec.type);
}

SpectrumSpec spectrum_for(const SpectralFilter& spec) {
  return {spec.laplacian, spec.mass,
          std::holds_alternative<Heat>(spec.type) ? SpectrumSpec{}.k : pairs_needed(spec),
          spec.basis_precision};
}

TooFewPairs::TooFewPairs(const SpectralFilter& spec, int available)
    : ParameterError("the basis has " + std::to_string(available) + " eigenpairs but a " +
                     type_name(spec) + " filter needs " + std::to_string(pairs_needed(spec))),
      needed(pairs_needed(spec)),
      available(available) {}

Eigen::MatrixX3d apply_spectral_filter(const SpectralFilter& spec, const Eigenbasis& basis,
                                       const Eigen::MatrixX3d& coefficients,
                                       const Eigen::MatrixX3d& positions) {
  if (pairs_needed(spec) > basis.size()) throw TooFewPairs(spec, basis.size());
  const auto transfer = [&](const Eigen::VectorXd& gains) {
    return transfer_filter(basis, positions, coefficients, gains);
  };
  return std::visit(Overloaded{
                        [&](const Lowpass& f) { return lowpass_filter(basis, coefficients, f.k); },
                        [&](const Bandreject& f) {
                          return transfer(bandreject_gains(basis.size(), f.frequencies));
                        },
                        [&](const Transfer& f) {
                          return transfer(Eigen::Map<const Eigen::VectorXd>(
                              f.gains.data(), static_cast<Eigen::Index>(f.gains.size())));
                        },
                        [&](const Heat& f) { return transfer(heat_gains(basis.eigenvalues, f.t)); },
                    },
                    spec.type);
}

Eigen::MatrixX3d apply_smoothing(const Smoothing& spec, const Mesh& mesh,
                                 const std::atomic<bool>* cancel) {
  return std::visit(
      Overloaded{
          [&](const LaplacianExplicit& f) {
            return explicit_smoothing(mesh, spec.weights, f.lambda, spec.iterations, cancel);
          },
          [&](const Taubin& f) {
            return taubin_smoothing(mesh, spec.weights, f.lambda, f.mu, spec.iterations, cancel);
          },
          [&](const LaplacianImplicit& f) {
            return implicit_smoothing(mesh, spec.weights,
                                      f.t.value_or(default_implicit_time_step(mesh, spec.weights)),
                                      spec.iterations, f.mass, cancel);
          },
      },
      spec.type);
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
  fields.only(takes, what);

  spec.laplacian = laplacian_field(fields);
  if (spec.method == EditMethod::arap && spec.laplacian != LaplacianKind::cotan)
    throw ParameterError("ARAP uses cotangent weights: " + fields.label("laplacian") + " " +
                         to_string(spec.laplacian) + " is for the laplacian method");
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
  if (fields.is_object("roi")) {
    spec.roi_ball = parse_roi(*fields.object("roi"), limits);
  } else if (auto ids = fields.integers("roi", limits.vertices)) {
    spec.roi = std::move(*ids);
    check_ids(fields, "roi", spec.roi, limits);
  } else {
    throw ParameterError(what + " needs " + fields.label("roi") + " (" +
                         fields.example("roi", Fields::Shape::ids) + ", or " +
                         fields.example("roi", Fields::Shape::ball) + ")");
  }
  spec.anchors = fields.integers("anchors", limits.vertices).value_or(std::vector<int>{});
  check_ids(fields, "anchors", spec.anchors, limits);
  auto handles = fields.handles("handles", limits.vertices);
  if (!handles || handles->empty())
    throw ParameterError(
        what + " needs at least one handle: " + fields.example("handles", Fields::Shape::handles));
  // A region is found around its handle: that vertex must exist before anything reads it.
  std::vector<int> centres;
  for (const Handle& h : *handles)
    if (h.region > 0) centres.push_back(h.vertex);
  check_ids(fields, "handles", centres, limits);
  spec.handles = std::move(*handles);
  return spec;
}

EditProblem edit_problem(const EditSpec& spec, const Mesh& mesh, const Eigen::MatrixX3d* rest,
                         const FindBall& find_ball) {
  EditProblem problem;
  if (spec.method == EditMethod::stretch) {
    StretchSetup setup = stretch_setup(mesh, spec.axis, spec.rate);
    problem.region = std::move(setup.region);
    problem.targets = setup.handle_targets;
    return problem;
  }
  const auto ball = [&](const RoiBall& b) { return find_ball ? find_ball(b) : apply_roi(b, mesh); };
  problem.region.roi = spec.roi_ball ? ball(*spec.roi_ball) : spec.roi;
  problem.region.anchors = spec.anchors;
  // A vertex moves with one handle at most: anchors and handles stay themselves, and a vertex in
  // two regions goes with the handle given first.
  std::unordered_set<int> taken(spec.anchors.begin(), spec.anchors.end());
  for (const Handle& h : spec.handles) taken.insert(h.vertex);
  const Eigen::MatrixX3d& from = rest ? *rest : mesh.positions;
  std::vector<Eigen::RowVector3d> targets;
  for (const Handle& h : spec.handles) {
    problem.region.handles.push_back(h.vertex);
    targets.push_back(h.position);
    if (h.region <= 0) continue;
    const Eigen::RowVector3d moved = h.position - from.row(h.vertex);
    for (const int v : ball({h.vertex, h.region}))
      if (taken.insert(v).second) {
        problem.region.handles.push_back(v);
        // As the page wrote it: rest + (target - rest of the handle), per coordinate.
        targets.push_back(from.row(v) + moved);
      }
  }
  problem.targets.resize(static_cast<Eigen::Index>(targets.size()), 3);
  for (std::size_t i = 0; i < targets.size(); ++i)
    problem.targets.row(static_cast<Eigen::Index>(i)) = targets[i];
  return problem;
}

namespace {
std::variant<LaplacianEditor, ArapEditor> make_editor(const EditSpec& spec, const Mesh& mesh,
                                                      const EditRegion& region,
                                                      const EditShared& shared) {
  if (spec.method == EditMethod::arap)
    return shared.arap ? ArapEditor(mesh, *shared.arap, region) : ArapEditor(mesh, region);
  return shared.operators ? LaplacianEditor(mesh, *shared.operators, spec.laplacian, region)
                          : LaplacianEditor(mesh, spec.laplacian, region);
}
}  // namespace

EditSession::EditSession(const EditSpec& spec, const Mesh& mesh, const EditRegion& region,
                         const EditShared& shared)
    : editor_(make_editor(spec, mesh, region, shared)) {}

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
  return with_precision(compute_eigenbasis(mesh, spec.laplacian, spec.mass, options, timings),
                        spec.basis_precision);
}

Eigenbasis apply_spectrum(const SpectrumSpec& spec, const LaplaceOperators& operators,
                          SpectrumOptions options, SpectrumTimings* timings) {
  options.k = spec.k;
  return with_precision(compute_eigenbasis(operators, spec.laplacian, spec.mass, options, timings),
                        spec.basis_precision);
}

}  // namespace lapmesh::requests
