#pragma once
// The requests both front ends serve, each a typed spec parsed in one step from its fields (a
// JSON body or command-line options, fields.h) with every default and range checked there, and
// applied to core by one function. The HTTP routes and the CLI commands only parse, apply and
// encode; proto/openapi.yaml and docs/http-api.md document the fields, `lapmesh CMD --help` the
// same names as options. Every error is a ParameterError naming the field and its range.
#include <atomic>
#include <functional>
#include <optional>
#include <string>
#include <string_view>
#include <variant>
#include <vector>

#include <Eigen/Core>

#include "lapmesh/arap.h"
#include "lapmesh/clean.h"
#include "lapmesh/editing.h"
#include "lapmesh/error.h"
#include "lapmesh/io/basis_file.h"
#include "lapmesh/laplacian.h"
#include "lapmesh/mass.h"
#include "lapmesh/mesh.h"
#include "lapmesh/operators.h"
#include "lapmesh/smoothing.h"
#include "lapmesh/spectrum.h"
#include "requests/fields.h"

namespace lapmesh::requests {

// ---- weld: how a mesh read is welded (an upload's `weld`, every CLI command's --weld) ---------

// "exact" (the default), "off", or a tolerance relative to the bounding-box diagonal, a number in
// [0, kMaxWeldTolerance] (0 is "exact"). `what` names the field in errors.
WeldOptions parse_weld(std::string_view text, std::string_view what);
// The canonical text of a weld: "exact", "off" or the tolerance's shortest round-trip text
// (parse_weld reads it back).
std::string weld_text(const WeldOptions& weld);
// Beyond a hundredth of the diagonal a weld no longer closes seams but collapses features, and
// the grid's cells hold so many points that welding costs more than reading.
constexpr double kMaxWeldTolerance = 0.01;

// ---- basis_precision: how a basis holds Phi (in memory, in the service's cache, in files) ------

// "float64" (the default: bit-exact) or "float32" (half the bytes; docs/eigenbasis.md states the
// error). `what` names the field in errors.
BasisPrecision parse_basis_precision(std::string_view text, std::string_view what);
// The field "basis_precision" of a spectrum or spectral filter request (float64 when absent).
BasisPrecision basis_precision_field(Fields& fields);
// "float64" or "float32", as parse_basis_precision reads it.
const char* to_string(BasisPrecision precision);
// What a message adds to a spectrum's name for its precision: "" for float64, else
// " (basis_precision float32)".
std::string precision_note(BasisPrecision precision);

// ---- positions: the shape a filter or an edit starts from
// ----------------------------------------

// The largest |coordinate| a mesh, start positions or an answer may have: beyond any real scale
// operators and filters fail (areas and squares overflow), and float32 and GLB cannot hold it.
constexpr double kMaxCoordinate = 1e15;

// "positions": the shape a filter or an edit starts from instead of the mesh's own positions (a
// result shown before, so that operations build on each other), x, y, z of each vertex in turn:
// exactly 3 x limits.vertices numbers, each finite with |x| <= kMaxCoordinate. nullopt when absent;
// ParameterError naming the field otherwise (a longer list is refused before it is built).
std::optional<Eigen::MatrixX3d> parse_positions(Fields& fields, const Limits& limits);
// The same as little-endian float32 bytes (12 per vertex); `what` names them in messages.
Eigen::MatrixX3d positions_from_float32(std::string_view bytes, const Limits& limits,
                                        const std::string& what);

// "base": a result the service holds (the id an answer to a request with "keep" named), the shape
// a filter or an edit starts from instead of positions sent: 32 lowercase hex digits, the
// SHA-256 prefix of its positions as float32-rounded doubles. nullopt when absent;
// ParameterError naming the field when malformed or given with "positions".
std::optional<std::string> parse_base(Fields& fields);

// ---- encoding: how a filter's or an edit's answer carries the positions ------------------------

// "encoding" of a whole-mesh octet-stream answer: "float32" (the default: x, y, z per vertex as
// float32), "quantized" (each coordinate as a uint16 over the positions' bounding box, half the
// bytes: within half a step, extent / 65535 per axis, of the float32 answer) or
// "quantized_normals" (those, then each vertex's area-weighted unit normal as two int8 of its
// octahedral map, for a display that needs no normals pass). The held result of "keep" stays
// float32 whatever the answer's encoding. ParameterError naming the choices when it is none of
// them.
enum class PositionsEncoding { float32, quantized, quantized_normals };
PositionsEncoding parse_positions_encoding(Fields& fields);

// ---- spectrum: {"laplacian", "mass", "k", "basis_precision"} ----------------------------------

struct SpectrumSpec {
  LaplacianKind laplacian = LaplacianKind::cotan;
  // Ignored for graph, whose M is the identity; always barycentric for robust (mass_kind_used).
  MassKind mass = MassKind::voronoi;
  int k = SpectrumOptions{}.k;  // 1 <= k <= limits.largest_k()
  // How the answer holds Phi: solved in doubles either way, then rounded for float32.
  BasisPrecision basis_precision = BasisPrecision::float64;
};
SpectrumSpec parse_spectrum(Fields& fields, const Limits& limits);
// What the answer says when k cut a cluster of equal eigenvalues (compute_eigenbasis returns it
// whole): "k = 20 cut a cluster of equal eigenvalues: 22 pairs returned".
std::string cluster_note(int k, int pairs);

// ---- filter: {"type", ...}, spectral or classical smoothing -------------------------------------

// Each filter type with the fields it alone takes; `kName` is its "type".
struct Lowpass {
  static constexpr const char* kName = "lowpass";
  int k = 0;  // frequencies kept, >= 1
  bool operator==(const Lowpass&) const = default;
};
struct Bandreject {
  static constexpr const char* kName = "bandreject";
  std::vector<int> frequencies;  // indices >= 0, at most largest_k of them
  bool operator==(const Bandreject&) const = default;
};
struct Transfer {
  static constexpr const char* kName = "transfer";
  std::vector<double> gains;  // from frequency 0, 1 past the list; at most largest_k of them
  bool operator==(const Transfer&) const = default;
};
struct Heat {
  static constexpr const char* kName = "heat";
  double t = 0;  // diffusion time >= 0
  bool operator==(const Heat&) const = default;
};
struct LaplacianExplicit {
  static constexpr const char* kName = "laplacian_explicit";
  double lambda = 0.5;  // (0, 1]
  bool operator==(const LaplacianExplicit&) const = default;
};
struct LaplacianImplicit {
  static constexpr const char* kName = "laplacian_implicit";
  // Time step >= 0; unset is default_implicit_time_step, which depends on the mesh.
  std::optional<double> t;
  MassKind mass = MassKind::voronoi;  // M of the cotan weights
  bool operator==(const LaplacianImplicit&) const = default;
};
struct Taubin {
  static constexpr const char* kName = "taubin";
  double lambda = 0.5;  // (0, 1]
  double mu = -0.53;    // [-1, -lambda)
  bool operator==(const Taubin&) const = default;
};

// A spectral filter: the eigenbasis it runs on (named as SpectrumSpec's) and its type.
struct SpectralFilter {
  LaplacianKind laplacian = LaplacianKind::cotan;
  MassKind mass = MassKind::voronoi;
  BasisPrecision basis_precision = BasisPrecision::float64;
  std::variant<Lowpass, Bandreject, Transfer, Heat> type;
  bool operator==(const SpectralFilter&) const = default;
};

// Classical smoothing: the fields its three types share and its type.
struct Smoothing {
  SmoothingWeights weights = SmoothingWeights::uniform;
  int iterations = 10;  // 1..10000
  std::variant<LaplacianExplicit, LaplacianImplicit, Taubin> type;
  bool operator==(const Smoothing&) const = default;
};

using FilterSpec = std::variant<SpectralFilter, Smoothing>;
FilterSpec parse_filter(Fields& fields, const Limits& limits);
// The spec's "type" ("lowpass", ..., "taubin").
const char* type_name(const FilterSpec& spec);

// The eigenpairs a spectral filter reads: k, the largest frequency + 1, the number of gains; 1
// for heat, which reads every pair of the basis it is given.
int pairs_needed(const SpectralFilter& spec);
// The spectrum a front end computes for a spectral filter it is given no basis for: the pairs
// the filter needs, or for the heat kernel, which changes every frequency and has no natural
// cut, the spectrum's default k.
SpectrumSpec spectrum_for(const SpectralFilter& spec);

// A basis with fewer than pairs_needed pairs: a ParameterError (the CLI's exit status 2) that
// the HTTP API answers 409, since a larger spectrum can be computed.
class TooFewPairs : public ParameterError {
 public:
  TooFewPairs(const SpectralFilter& spec, int available);
  int needed = 0, available = 0;
};

// Applies a spectral filter. Inputs: basis (n x k), coefficients =
// spectral_coefficients(basis, positions). Output: n x 3. Throws TooFewPairs.
Eigen::MatrixX3d apply_spectral_filter(const SpectralFilter& spec, const Eigenbasis& basis,
                                       const Eigen::MatrixX3d& coefficients,
                                       const Eigen::MatrixX3d& positions);

// Applies a classical smoothing filter; `cancel` as in smoothing.h. Output: n x 3.
Eigen::MatrixX3d apply_smoothing(const Smoothing& spec, const Mesh& mesh,
                                 const std::atomic<bool>* cancel = nullptr);

// ---- roi: {"center", "radius"} ------------------------------------------------------------------

struct RoiBall {
  int center = 0;
  double radius = 0;  // along edges, >= 0
};
RoiBall parse_roi(Fields& fields, const Limits& limits);
std::vector<int> apply_roi(const RoiBall& ball, const Mesh& mesh);  // ascending ids

// ---- edit: {"method", ...} ----------------------------------------------------------------------

enum class EditMethod { laplacian, arap, stretch };
const char* to_string(EditMethod method);

struct EditSpec {
  EditMethod method = EditMethod::laplacian;
  LaplacianKind laplacian = LaplacianKind::cotan;  // laplacian and stretch; ARAP is cotan
  // laplacian, arap: the ROI as ids or a ball, anchors, handles.
  std::vector<int> roi;
  std::optional<RoiBall> roi_ball;
  std::vector<int> anchors;
  std::vector<Handle> handles;
  int iterations = ArapOptions{}.max_iterations;  // arap: at most this many, >= 1
  // stretch: the axis (0, 1, 2 for x, y, z) and the rate.
  int axis = 1;
  double rate = 0.3;
};
EditSpec parse_edit(Fields& fields, const Limits& limits);

// What an edit solves for: its region and its handles' targets (the ROI ball, the handles'
// regions and the stretch preset resolved on the mesh).
struct EditProblem {
  EditRegion region;
  Eigen::MatrixX3d targets;  // one row per handle
};
// The vertices of a ball as a front end finds them (the HTTP API from its cache); unset:
// apply_roi on the edit's mesh.
using FindBall = std::function<std::vector<int>(const RoiBall&)>;
// Inputs: spec; mesh (its stored shape: ids and the distances of balls); rest, the positions the
// edit starts from (null: mesh.positions; the stretch reads mesh's). Each handle with a region
// (Handle::region > 0) brings, after it, the vertices of the ball {vertex, region} that are
// neither anchors nor handles nor taken by an earlier handle's region (ascending ids), each moved
// by its handle's displacement from rest: the same vertices and targets as those listed.
EditProblem edit_problem(const EditSpec& spec, const Mesh& mesh,
                         const Eigen::MatrixX3d* rest = nullptr, const FindBall& find_ball = {});

// What an edit's solve gives.
struct EditOutcome {
  Eigen::MatrixX3d positions;  // every vertex
  int free_vertices = 0;
  int iterations = 0;  // ARAP
  bool converged = false;
  std::vector<double> energies;
};

// The editor an edit spec asks for on its problem's region (the Laplacian editor of the spec's
// Laplacian for laplacian and stretch, ARAP for arap), with its factorisation: built once, then
// solved per set of targets. The CLI solves once (apply_edit); the HTTP API caches sessions, so
// that a drag costs one solve per frame. Throws what the editor's constructor throws.
// What the editing sessions of one mesh (its stored positions) may share, built once per mesh
// by a front end that keeps them (the HTTP API's cache); null: the session builds its own.
struct EditShared {
  // laplace_operators(spec.laplacian, MassKind::voronoi, ...) of the mesh (laplacian, stretch).
  const LaplaceOperators* operators = nullptr;
  const ArapWeights* arap = nullptr;  // arap_weights(mesh) (arap)
};

class EditSession {
 public:
  EditSession(const EditSpec& spec, const Mesh& mesh, const EditRegion& region,
              const EditShared& shared = {});
  // Positions for the handle targets of a spec of the same session (its per-solve fields: ARAP's
  // iterations). ARAP stops once `cancel` is set (Cancelled) and continues from `warm` when given
  // (a drag); the Laplacian editor ignores both. Thread-safe as the editors are.
  EditOutcome solve(const EditSpec& spec, const Eigen::MatrixX3d& targets,
                    const std::atomic<bool>* cancel = nullptr, ArapWarmStart* warm = nullptr) const;
  int free_vertex_count() const;
  // Bytes the session holds (the editor's memory_bytes), what a cache charges for it.
  std::size_t memory_bytes() const;

 private:
  std::variant<LaplacianEditor, ArapEditor> editor_;
};

// Solves an edit once, without a cached session; `cancel` as in EditSession::solve.
EditOutcome apply_edit(const EditSpec& spec, const Mesh& mesh,
                       const std::atomic<bool>* cancel = nullptr);

// ---- spectrum, applied ----------------------------------------------------------------------

// The spectrum a spec asks for: core's compute_eigenbasis on the spec's operator with its k, Phi
// held at its basis_precision (with_precision). `options` carries what the front end adds (method,
// progress, cancel, locked pairs); its k is the spec's.
Eigenbasis apply_spectrum(const SpectrumSpec& spec, const Mesh& mesh, SpectrumOptions options = {},
                          SpectrumTimings* timings = nullptr);
// The same on the spec's operators built beforehand (laplace_operators of its kinds), for a
// front end that keeps them (the HTTP API's cache): the robust Laplacian is built once.
Eigenbasis apply_spectrum(const SpectrumSpec& spec, const LaplaceOperators& operators,
                          SpectrumOptions options = {}, SpectrumTimings* timings = nullptr);

}  // namespace lapmesh::requests
