// The request layer: a request given as a JSON body and as command-line options parses to the
// same spec, the defaults both front ends share, and every range error naming its field.
#include <algorithm>
#include <fstream>
#include <functional>
#include <limits>
#include <set>
#include <sstream>
#include <string>
#include <variant>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "cli/cli.h"
#include "lapmesh/error.h"
#include "lapmesh/filters.h"
#include "requests/requests.h"
#include "support.h"

namespace lapmesh {
namespace {

using nlohmann::json;
using requests::Limits;

cli::Args args_of(const std::string& text) {
  std::istringstream in(text);
  std::vector<std::string> tokens;
  for (std::string token; in >> token;) tokens.push_back(token);
  return cli::Args(tokens);
}

// Parses `body` and `flags` with the same parser; every flag must be used.
template <class Spec>
std::pair<Spec, Spec> both(std::function<Spec(requests::Fields&, const Limits&)> parse,
                           const json& body, const std::string& flags, Limits limits = {}) {
  requests::JsonFields json_fields(body);
  const Spec from_json = parse(json_fields, limits);
  cli::Args args = args_of(flags);
  requests::OptionFields option_fields(args);
  const Spec from_flags = parse(option_fields, limits);
  EXPECT_NO_THROW(args.positionals({})) << flags << ": an option was left unread";
  return {from_json, from_flags};
}

void expect_same(const requests::FilterSpec& a, const requests::FilterSpec& b) {
  EXPECT_STREQ(requests::type_name(a), requests::type_name(b));
  EXPECT_TRUE(a == b);
}

void expect_same(const requests::EditSpec& a, const requests::EditSpec& b) {
  EXPECT_EQ(a.method, b.method);
  EXPECT_EQ(a.laplacian, b.laplacian);
  EXPECT_EQ(a.roi, b.roi);
  ASSERT_EQ(a.roi_ball.has_value(), b.roi_ball.has_value());
  if (a.roi_ball) {
    EXPECT_EQ(a.roi_ball->center, b.roi_ball->center);
    EXPECT_EQ(a.roi_ball->radius, b.roi_ball->radius);
  }
  EXPECT_EQ(a.anchors, b.anchors);
  ASSERT_EQ(a.handles.size(), b.handles.size());
  for (std::size_t i = 0; i < a.handles.size(); ++i) {
    EXPECT_EQ(a.handles[i].vertex, b.handles[i].vertex);
    EXPECT_EQ(a.handles[i].position, b.handles[i].position);
    EXPECT_EQ(a.handles[i].region, b.handles[i].region);
  }
  EXPECT_EQ(a.iterations, b.iterations);
  EXPECT_EQ(a.axis, b.axis);
  EXPECT_EQ(a.rate, b.rate);
}

TEST(Requests, SpectrumFromJsonAndFromFlagsIsTheSame) {
  const auto [a, b] = both<requests::SpectrumSpec>(
      requests::parse_spectrum, {{"laplacian", "graph"}, {"mass", "barycentric"}, {"k", 20}},
      "--laplacian graph --mass barycentric --k 20");
  EXPECT_EQ(a.laplacian, LaplacianKind::graph);
  EXPECT_EQ(a.mass, MassKind::barycentric);
  EXPECT_EQ(a.k, 20);
  EXPECT_EQ(b.laplacian, a.laplacian);
  EXPECT_EQ(b.mass, a.mass);
  EXPECT_EQ(b.k, a.k);
}

TEST(Requests, BasisPrecisionIsParsedOnceForSpectraAndSpectralFilters) {
  const auto [a, b] = both<requests::SpectrumSpec>(requests::parse_spectrum,
                                                   {{"k", 20}, {"basis_precision", "float32"}},
                                                   "--k 20 --basis-precision float32");
  EXPECT_EQ(a.basis_precision, BasisPrecision::float32);
  EXPECT_EQ(b.basis_precision, BasisPrecision::float32);
  const auto [d, e] = both<requests::SpectrumSpec>(requests::parse_spectrum, json::object(), "");
  EXPECT_EQ(d.basis_precision, BasisPrecision::float64);
  const auto [f, g] = both<requests::FilterSpec>(
      requests::parse_filter, {{"type", "lowpass"}, {"k", 5}, {"basis_precision", "float32"}},
      "--type lowpass --k 5 --basis-precision float32", {.vertices = 100});
  expect_same(f, g);
  const auto& spectral = std::get<requests::SpectralFilter>(f);
  EXPECT_EQ(spectral.basis_precision, BasisPrecision::float32);
  // The spectrum a filter computes for itself (lapmesh filter, Python) is held as it asks.
  EXPECT_EQ(requests::spectrum_for(spectral).basis_precision, BasisPrecision::float32);
  json body = {{"basis_precision", "float16"}};
  requests::JsonFields fields(body);
  try {
    requests::parse_spectrum(fields, {});
    ADD_FAILURE() << "float16 was accepted";
  } catch (const ParameterError& e) {
    EXPECT_STREQ(e.what(), "\"basis_precision\" must be \"float64\" or \"float32\", got 'float16'");
  }
  // Smoothing runs on no basis: it does not take the field.
  json smoothing = {{"type", "taubin"}, {"basis_precision", "float32"}};
  requests::JsonFields smoothing_fields(smoothing);
  EXPECT_THROW(requests::parse_filter(smoothing_fields, {.vertices = 100}), ParameterError);
}

TEST(Requests, RobustHasOneMassWhicheverIsNamed) {
  for (const char* mass : {"voronoi", "barycentric"}) {
    const auto [a, b] = both<requests::SpectrumSpec>(
        requests::parse_spectrum, {{"laplacian", "robust"}, {"mass", mass}},
        std::string("--laplacian robust --mass ") + mass);
    EXPECT_EQ(a.laplacian, LaplacianKind::robust);
    EXPECT_EQ(a.mass, MassKind::barycentric) << mass;
    EXPECT_EQ(b.mass, MassKind::barycentric) << mass;
  }
  const auto [a, b] = both<requests::SpectrumSpec>(requests::parse_spectrum,
                                                   {{"laplacian", "robust"}}, "--laplacian robust");
  EXPECT_EQ(a.mass, MassKind::barycentric);
  EXPECT_EQ(b.mass, MassKind::barycentric);
}

TEST(Requests, EveryFilterFromJsonAndFromFlagsIsTheSame) {
  test::TempDir dir;
  { std::ofstream(dir / "frequencies.txt") << "3\n4 9\n"; }
  const std::pair<json, std::string> cases[] = {
      {{{"type", "lowpass"}, {"k", 30}, {"laplacian", "graph"}},
       "--type lowpass --k 30 --laplacian graph"},
      {{{"type", "bandreject"}, {"frequencies", {3, 4, 9}}},
       "--type bandreject --frequencies 3,4,9"},
      {{{"type", "bandreject"}, {"frequencies", {3, 4, 9}}},
       "--type bandreject --frequencies @" + (dir / "frequencies.txt")},
      {{{"type", "transfer"}, {"gains", {1, 0.5, 2}}, {"mass", "barycentric"}},
       "--type transfer --gains 1,0.5,2 --mass barycentric"},
      {{{"type", "heat"}, {"t", 0.25}}, "--type heat --t 0.25"},
      {{{"type", "laplacian_explicit"}, {"lambda", 0.3}, {"iterations", 7}},
       "--type laplacian_explicit --lambda 0.3 --iterations 7"},
      {{{"type", "laplacian_implicit"}, {"weights", "cotan"}, {"t", 1e-4}, {"mass", "barycentric"}},
       "--type laplacian_implicit --weights cotan --t 1e-4 --mass barycentric"},
      {{{"type", "laplacian_implicit"}}, "--type laplacian_implicit"},
      {{{"type", "taubin"},
        {"lambda", 0.4},
        {"mu", -0.45},
        {"weights", "cotan"},
        {"iterations", 3}},
       "--type taubin --lambda 0.4 --mu -0.45 --weights cotan --iterations 3"},
  };
  for (const auto& [body, flags] : cases) {
    SCOPED_TRACE(flags);
    const auto [a, b] = both<requests::FilterSpec>(requests::parse_filter, body, flags);
    EXPECT_EQ(requests::type_name(a), body.at("type").get<std::string>());
    expect_same(a, b);
  }
  // Each type holds its fields: the first case is lowpass k 30 on the graph basis.
  requests::JsonFields fields(cases[0].first);
  const auto lowpass = std::get<requests::SpectralFilter>(requests::parse_filter(fields, {}));
  EXPECT_EQ(lowpass.laplacian, LaplacianKind::graph);
  EXPECT_EQ(std::get<requests::Lowpass>(lowpass.type).k, 30);
}

requests::SpectralFilter spectral(const json& body) {
  requests::JsonFields fields(body);
  return std::get<requests::SpectralFilter>(requests::parse_filter(fields, {}));
}

TEST(Requests, PairsNeededIsWhatEachSpectralFilterReads) {
  const std::pair<json, int> cases[] = {
      {{{"type", "lowpass"}, {"k", 12}}, 12},
      {{{"type", "bandreject"}, {"frequencies", {3, 9, 4}}}, 10},
      {{{"type", "bandreject"}, {"frequencies", json::array()}}, 1},
      {{{"type", "transfer"}, {"gains", {1, 0.5, 0}}}, 3},
      {{{"type", "transfer"}, {"gains", json::array()}}, 1},
      {{{"type", "heat"}, {"t", 0.5}}, 1},  // any basis: it reads every pair
  };
  for (const auto& [body, needed] : cases) {
    SCOPED_TRACE(body.dump());
    const requests::SpectralFilter spec = spectral(body);
    EXPECT_EQ(requests::pairs_needed(spec), needed);
    // Computed for the filter when no basis is given: what it reads, and for the heat kernel,
    // which has no natural cut, the spectrum's default k.
    const requests::SpectrumSpec spectrum = requests::spectrum_for(spec);
    EXPECT_EQ(spectrum.k, body["type"] == "heat" ? 100 : needed);
    EXPECT_EQ(spectrum.laplacian, spec.laplacian);
    EXPECT_EQ(spectrum.mass, spec.mass);
  }
  const auto robust = requests::spectrum_for(
      spectral({{"type", "lowpass"}, {"k", 3}, {"laplacian", "robust"}, {"mass", "voronoi"}}));
  EXPECT_EQ(robust.laplacian, LaplacianKind::robust);
  EXPECT_EQ(robust.mass, MassKind::barycentric);
}

TEST(Requests, ABasisWithTooFewPairsIsTooFewPairs) {
  const Mesh mesh = test::clean_test_mesh("hand_lowres.obj");
  SpectrumOptions options;
  options.k = 6;
  const Eigenbasis basis =
      compute_eigenbasis(mesh, LaplacianKind::cotan, MassKind::voronoi, options);
  const Eigen::MatrixX3d c = spectral_coefficients(basis, mesh.positions);
  const std::pair<json, int> too_many[] = {
      {{{"type", "lowpass"}, {"k", 7}}, 7},
      {{{"type", "bandreject"}, {"frequencies", {6}}}, 7},
      {{{"type", "transfer"}, {"gains", {1, 1, 1, 1, 1, 1, 0}}}, 7},
  };
  for (const auto& [body, needed] : too_many) {
    SCOPED_TRACE(body.dump());
    try {
      requests::apply_spectral_filter(spectral(body), basis, c, mesh.positions);
      ADD_FAILURE() << "applied";
    } catch (const requests::TooFewPairs& e) {
      EXPECT_EQ(e.needed, needed);
      EXPECT_EQ(e.available, 6);
      EXPECT_EQ(std::string(e.what()), "the basis has 6 eigenpairs but a " +
                                           body["type"].get<std::string>() + " filter needs " +
                                           std::to_string(needed));
    }
  }
  // What fits is applied: lowpass 6 of 6 pairs, the heat kernel on all of them.
  EXPECT_NO_THROW(requests::apply_spectral_filter(spectral({{"type", "lowpass"}, {"k", 6}}), basis,
                                                  c, mesh.positions));
  EXPECT_NO_THROW(requests::apply_spectral_filter(spectral({{"type", "heat"}, {"t", 1}}), basis, c,
                                                  mesh.positions));
}

TEST(Requests, EveryEditFromJsonAndFromFlagsIsTheSame) {
  test::TempDir dir;
  { std::ofstream(dir / "roi.txt") << "1 2 3\n4\n"; }
  const Limits limits{.vertices = 100};
  const json handles = json::array(
      {{{"vertex", 2}, {"position", {0.5, 1, -2}}}, {{"vertex", 3}, {"position", {0, 0, 1e-3}}}});
  const std::pair<json, std::string> cases[] = {
      {{{"roi", {1, 2, 3, 4}}, {"anchors", {1}}, {"handles", handles}, {"laplacian", "graph"}},
       "--roi 1,2,3,4 --anchors 1 --handle 2:0.5,1,-2 --handle 3:0,0,1e-3 --laplacian graph"},
      {{{"method", "laplacian"}, {"roi", {1, 2, 3, 4}}, {"handles", handles}},
       "--method laplacian --roi @" + (dir / "roi.txt") +
           " --handle 2:0.5,1,-2 --handle 3:0,0,1e-3"},
      {{{"method", "arap"},
        {"roi", {{"center", 2}, {"radius", 0.5}}},
        {"handles", handles},
        {"iterations", 4}},
       "--method arap --roi-center 2 --roi-radius 0.5 --handle 2:0.5,1,-2 --handle 3:0,0,1e-3 "
       "--iterations 4"},
      {{{"roi", {1, 2, 3, 4}},
        {"handles", json::array({{{"vertex", 2}, {"position", {0.5, 1, -2}}, {"region", 0.25}},
                                 {{"vertex", 3}, {"position", {0, 0, 1e-3}}}})}},
       "--roi 1,2,3,4 --handle 2:0.5,1,-2:0.25 --handle 3:0,0,1e-3"},
      {{{"method", "stretch"}, {"axis", "z"}, {"rate", -0.2}},
       "--method stretch --axis z --rate -0.2"},
  };
  for (const auto& [body, flags] : cases) {
    SCOPED_TRACE(flags);
    const auto [a, b] = both<requests::EditSpec>(requests::parse_edit, body, flags, limits);
    expect_same(a, b);
  }
}

TEST(Requests, AHandlesRegionBringsItsBallLessAnchorsHandlesAndEarlierRegions) {
  const Mesh mesh = test::clean_test_mesh("hand_lowres.obj");
  const std::vector<int> first = requests::apply_roi({100, 0.07}, mesh);
  ASSERT_GT(first.size(), 4u);
  const int second = first.back(), anchor = first.front();
  requests::EditSpec spec;
  spec.roi = requests::apply_roi({100, 0.2}, mesh);
  spec.anchors = {anchor};
  spec.handles = {{100, {1, 2, 3}, 0.07}, {second, {-1, 0, 0.5}, 0.06}};
  // Another rest shape than the mesh's: the targets follow it, the balls the mesh's.
  const Eigen::MatrixX3d rest = mesh.positions * 1.5;
  const requests::EditProblem problem = requests::edit_problem(spec, mesh, &rest);
  std::vector<int> handles;
  std::vector<Eigen::RowVector3d> targets;
  std::set<int> taken = {anchor, 100, second};
  for (const auto& h : spec.handles) {
    handles.push_back(h.vertex);
    targets.push_back(h.position);
    for (int v : requests::apply_roi({h.vertex, h.region}, mesh))
      if (taken.insert(v).second) {
        handles.push_back(v);
        targets.push_back(rest.row(v) + (h.position - rest.row(h.vertex)));
      }
  }
  EXPECT_EQ(problem.region.handles, handles);
  EXPECT_EQ(problem.region.anchors, spec.anchors);
  ASSERT_EQ(problem.targets.rows(), static_cast<Eigen::Index>(targets.size()));
  for (std::size_t i = 0; i < targets.size(); ++i)
    EXPECT_EQ(Eigen::RowVector3d(problem.targets.row(static_cast<Eigen::Index>(i))), targets[i]);
  // Each vertex moves with one handle at most, and the regions overlapped (the second one lost
  // what the first took).
  EXPECT_EQ(std::set<int>(handles.begin(), handles.end()).size(), handles.size());
  const std::vector<int> ball2 = requests::apply_roi({second, 0.06}, mesh);
  EXPECT_TRUE(std::any_of(ball2.begin(), ball2.end(), [&](int v) {
    return v != second && std::find(first.begin(), first.end(), v) != first.end();
  }));
  // Without regions the handles are themselves only.
  for (auto& h : spec.handles) h.region = 0;
  EXPECT_EQ(requests::edit_problem(spec, mesh, &rest).region.handles,
            (std::vector<int>{100, second}));
}

TEST(Requests, DefaultsAreTheSameForBothFrontEnds) {
  const auto spectrum = both<requests::SpectrumSpec>(requests::parse_spectrum, json::object(), "");
  for (const auto& spec : {spectrum.first, spectrum.second}) {
    EXPECT_EQ(spec.laplacian, LaplacianKind::cotan);
    EXPECT_EQ(spec.mass, MassKind::voronoi);
    EXPECT_EQ(spec.k, 100);
  }
  EXPECT_EQ(SpectrumOptions{}.k, 100);  // core's default is the same
  const auto taubin =
      both<requests::FilterSpec>(requests::parse_filter, {{"type", "taubin"}}, "--type taubin");
  for (const auto& spec : {taubin.first, taubin.second}) {
    const auto& smoothing = std::get<requests::Smoothing>(spec);
    EXPECT_EQ(smoothing.weights, SmoothingWeights::uniform);
    EXPECT_EQ(smoothing.iterations, 10);
    EXPECT_EQ(std::get<requests::Taubin>(smoothing.type).lambda, 0.5);
    EXPECT_EQ(std::get<requests::Taubin>(smoothing.type).mu, -0.53);
  }
  const auto implicit = both<requests::FilterSpec>(
      requests::parse_filter, {{"type", "laplacian_implicit"}}, "--type laplacian_implicit");
  for (const auto& spec : {implicit.first, implicit.second}) {
    const auto& type =
        std::get<requests::LaplacianImplicit>(std::get<requests::Smoothing>(spec).type);
    EXPECT_FALSE(type.t.has_value());  // default_implicit_time_step, from the mesh
    EXPECT_EQ(type.mass, MassKind::voronoi);
  }
  const auto stretch =
      both<requests::EditSpec>(requests::parse_edit, {{"method", "stretch"}}, "--method stretch");
  for (const auto& spec : {stretch.first, stretch.second}) {
    EXPECT_EQ(spec.axis, 1);
    EXPECT_EQ(spec.rate, 0.3);
    EXPECT_EQ(spec.laplacian, LaplacianKind::cotan);
  }
  const json handle = {{{"vertex", 1}, {"position", {0, 0, 0}}}};
  const auto arap = both<requests::EditSpec>(
      requests::parse_edit, {{"method", "arap"}, {"roi", {1, 2}}, {"handles", handle}},
      "--method arap --roi 1,2 --handle 1:0,0,0", Limits{.vertices = 10});
  EXPECT_EQ(arap.first.iterations, 100);
  EXPECT_EQ(arap.second.iterations, 100);
}

// `body` and `flags` must both fail, each message holding its own text.
void expect_errors(std::function<void(requests::Fields&, const Limits&)> parse, const json& body,
                   const std::string& json_message, const std::string& flags,
                   const std::string& flags_message, Limits limits = {}) {
  SCOPED_TRACE(body.dump() + " / " + flags);
  requests::JsonFields json_fields(body);
  try {
    parse(json_fields, limits);
    ADD_FAILURE() << "JSON parsed";
  } catch (const ParameterError& e) {
    EXPECT_NE(std::string(e.what()).find(json_message), std::string::npos) << e.what();
  }
  if (flags.empty()) return;
  cli::Args args = args_of(flags);
  requests::OptionFields option_fields(args);
  try {
    parse(option_fields, limits);
    ADD_FAILURE() << "flags parsed";
  } catch (const ParameterError& e) {
    EXPECT_NE(std::string(e.what()).find(flags_message), std::string::npos) << e.what();
  }
}

TEST(Requests, EveryRangeErrorNamesItsFieldAndRange) {
  const auto filter = [](requests::Fields& f, const Limits& l) { requests::parse_filter(f, l); };
  const auto spectrum = [](requests::Fields& f, const Limits& l) {
    requests::parse_spectrum(f, l);
  };
  const auto edit = [](requests::Fields& f, const Limits& l) { requests::parse_edit(f, l); };
  const auto roi = [](requests::Fields& f, const Limits& l) { requests::parse_roi(f, l); };
  const Limits small{.vertices = 5, .max_k = 500};  // k at most 4

  expect_errors(spectrum, {{"k", 5}},
                "\"k\" must be between 1 and 4 (this mesh's 5 vertices allow at most 4 eigenpairs; "
                "--max-k 500), got 5",
                "--k 5", "--k must be between 1 and 4", small);
  expect_errors(spectrum, {{"k", 0}}, "\"k\" must be at least 1, got 0", "--k 0",
                "--k must be at least 1, got 0");
  expect_errors(spectrum, {{"laplacian", "umbrella"}},
                "\"laplacian\": unknown Laplacian 'umbrella'", "--laplacian umbrella",
                "--laplacian: unknown Laplacian 'umbrella'");
  expect_errors(spectrum, {{"laplacain", "graph"}},
                "unknown field \"laplacain\" for a spectrum request", "", "");

  expect_errors(filter, {{"type", "sharpen"}},
                "\"type\" must be one of lowpass, bandreject, transfer, heat, "
                "laplacian_explicit, laplacian_implicit, taubin; got \"sharpen\"",
                "--type sharpen", "--type must be one of lowpass");
  expect_errors(filter, json::object(), "a filter needs \"type\": one of", "", "");
  expect_errors(filter, {{"type", "lowpass"}, {"k", 0}},
                "\"k\" (the frequencies kept) must be at least 1, got 0", "--type lowpass --k 0",
                "--k (the frequencies kept) must be at least 1, got 0");
  expect_errors(filter, {{"type", "lowpass"}}, "a lowpass filter needs \"k\"", "--type lowpass",
                "a lowpass filter needs --k");
  expect_errors(filter, {{"type", "bandreject"}, {"frequencies", {1, -1}}},
                "\"frequencies\": frequency -1 is negative", "--type bandreject --frequencies 1,-1",
                "--frequencies: frequency -1 is negative");
  expect_errors(filter, {{"type", "heat"}, {"t", -1}}, "\"t\" must be a finite number >= 0, got -1",
                "--type heat --t -1", "--t must be a finite number >= 0, got -1");
  expect_errors(filter, {{"type", "taubin"}, {"iterations", 10001}},
                "\"iterations\" must be between 1 and 10000, got 10001",
                "--type taubin --iterations 10001",
                "--iterations must be between 1 and 10000, got 10001");
  expect_errors(filter, {{"type", "laplacian_explicit"}, {"lambda", 0}},
                "\"lambda\" must be in (0, 1], got 0", "--type laplacian_explicit --lambda 0",
                "--lambda must be in (0, 1], got 0");
  expect_errors(filter, {{"type", "taubin"}, {"mu", -0.4}},
                "\"mu\" must be in [-1, -lambda) = [-1, -0.5), got -0.4", "--type taubin --mu -0.4",
                "--mu must be in [-1, -lambda) = [-1, -0.5), got -0.4");
  expect_errors(filter, {{"type", "laplacian_implicit"}, {"t", -2}},
                "\"t\" must be a finite number >= 0, got -2", "--type laplacian_implicit --t -2",
                "--t must be a finite number >= 0, got -2");
  expect_errors(filter, {{"type", "taubin"}, {"weights", "umbrella"}},
                "\"weights\": unknown smoothing weights 'umbrella'",
                "--type taubin --weights umbrella",
                "--weights: unknown smoothing weights 'umbrella'");
  expect_errors(filter, {{"type", "laplacian_implicit"}, {"lambda", 1}},
                "unknown field \"lambda\" for a laplacian_implicit filter (it takes "
                "\"iterations\", \"mass\", \"t\", \"type\", \"weights\")",
                "", "");
  // List caps, checked before the list is built: gains and frequencies at most largest_k.
  expect_errors(filter, {{"type", "transfer"}, {"gains", {1, 1, 1, 1, 1}}},
                "\"gains\" has 5 items, more than the 4 it may have",
                "--type transfer --gains 1,1,1,1,1",
                "--gains has 5 items, more than the 4 it may have", small);
  expect_errors(filter, {{"type", "bandreject"}, {"frequencies", {0, 1, 2, 3, 0}}},
                "\"frequencies\" has 5 items", "--type bandreject --frequencies 0,1,2,3,0",
                "--frequencies has 5 items", small);
  expect_errors(filter, {{"type", "transfer"}, {"gains", {1, "x"}}},
                "\"gains\" must be an array of finite numbers", "--type transfer --gains 1,x",
                "--gains: expected a finite number, got 'x'");

  const json handle = {{{"vertex", 1}, {"position", {0, 0, 0}}}};
  expect_errors(edit, {{"method", "twist"}},
                "\"method\" must be one of laplacian, arap, stretch; got \"twist\"",
                "--method twist", "--method must be one of laplacian, arap, stretch; got 'twist'");
  expect_errors(edit, {{"roi", {1, 2}}, {"handles", handle}, {"anchors", {7}}},
                "\"anchors\": vertex 7 does not exist (the mesh has 5 vertices)",
                "--roi 1,2 --handle 1:0,0,0 --anchors 7", "--anchors: vertex 7 does not exist",
                small);
  expect_errors(edit, {{"roi", {1, 2, 3, 4, 0, 1}}, {"handles", handle}},
                "\"roi\" has 6 items, more than the 5 it may have",
                "--roi 1,2,3,4,0,1 --handle 1:0,0,0", "--roi has 6 items, more than the 5", small);
  expect_errors(edit,
                {{"roi", {1}},
                 {"handles",
                  json::array({handle[0], handle[0], handle[0], handle[0], handle[0], handle[0]})}},
                "\"handles\" has 6 items",
                "--roi 1 --handle 1:0,0,0 --handle 1:0,0,0 --handle 1:0,0,0 "
                "--handle 1:0,0,0 --handle 1:0,0,0 --handle 1:0,0,0",
                "--handle has 6 items", small);
  expect_errors(edit, {{"roi", {{"center", 9}, {"radius", 1}}}, {"handles", handle}},
                "\"roi.center\" must be a vertex id in [0, 5), got 9",
                "--roi-center 9 --roi-radius 1 --handle 1:0,0,0",
                "--roi-center must be a vertex id in [0, 5), got 9", small);
  expect_errors(edit, {{"method", "arap"}, {"roi", {1}}, {"handles", handle}, {"iterations", 0}},
                "\"iterations\" must be at least 1, got 0",
                "--method arap --roi 1 --handle 1:0,0,0 --iterations 0",
                "--iterations must be at least 1, got 0", small);
  expect_errors(edit, {{"method", "arap"}, {"laplacian", "graph"}}, "ARAP uses cotangent weights",
                "--method arap --laplacian graph", "ARAP uses cotangent weights");
  expect_errors(edit, {{"method", "stretch"}, {"axis", "w"}},
                "\"axis\" must be one of x, y, z; got \"w\"", "--method stretch --axis w",
                "--axis must be one of x, y, z; got 'w'");
  expect_errors(edit, {{"method", "stretch"}, {"roi", {1}}},
                "unknown field \"roi\" for a stretch edit", "", "");
  expect_errors(edit, {{"method", "laplacian"}, {"iterations", 3}},
                "unknown field \"iterations\" for a laplacian edit", "", "");
  // The HTTP API's own fields are its own (server/processing.h): unknown to the request layer.
  expect_errors(edit, {{"roi", {1}}, {"handles", handle}, {"drag", "a"}},
                "unknown field \"drag\" for a laplacian edit", "", "", small);
  expect_errors(edit, {{"roi", {1}}, {"handles", handle}, {"answer", "roi"}},
                "unknown field \"answer\" for a laplacian edit", "", "", small);
  // What a missing field looks like, each source in its own words.
  expect_errors(
      edit, {{"handles", handle}},
      "a laplacian edit needs \"roi\" (ids, or {\"center\", \"radius\"})", "--handle 1:0,0,0",
      "a laplacian edit needs --roi (I,J,... or @FILE, or --roi-center V --roi-radius R)", small);
  expect_errors(edit, {{"roi", {1}}},
                "needs at least one handle: \"handles\": [{\"vertex\": i, \"position\": [x, y, "
                "z]}, ...]",
                "--roi 1", "needs at least one handle: --handle V:X,Y,Z", small);
  {  // The command line can say a field both ways; JSON cannot.
    cli::Args args = args_of("--roi 1 --roi-center 1 --roi-radius 2 --handle 1:0,0,0");
    requests::OptionFields fields(args);
    try {
      requests::parse_edit(fields, small);
      ADD_FAILURE() << "parsed";
    } catch (const ParameterError& e) {
      EXPECT_STREQ(e.what(), "give --roi or --roi-center with --roi-radius, not both");
    }
  }

  expect_errors(roi, {{"center", 1}}, "an ROI needs \"center\" and \"radius\"", "", "");
  expect_errors(roi, {{"center", 1}, {"radius", -1}},
                "\"radius\" must be a finite number >= 0, got -1", "", "", small);
}

TEST(Requests, StartPositionsAreThreePerVertexFiniteAndTheSameAsJsonOrFloat32) {
  const Limits two{.vertices = 2};
  const json empty = json::object();  // JsonFields keeps a reference: not a temporary
  requests::JsonFields none(empty);
  EXPECT_FALSE(requests::parse_positions(none, two).has_value());
  const json body = {{"positions", {1.5, -2, 3, 0.25, 5, -6}}};
  requests::JsonFields fields(body);
  const Eigen::MatrixX3d positions = *requests::parse_positions(fields, two);
  ASSERT_EQ(positions.rows(), 2);
  EXPECT_EQ(positions(0, 1), -2);
  EXPECT_EQ(positions(1, 0), 0.25);
  // The same values as little-endian float32 (exact in float32).
  const float values[] = {1.5f, -2, 3, 0.25f, 5, -6};
  const std::string bytes(reinterpret_cast<const char*>(values), sizeof values);
  EXPECT_EQ(requests::positions_from_float32(bytes, two, "the part"), positions);
  const auto throws = [](const std::function<void()>& parse, const std::string& message) {
    try {
      parse();
      ADD_FAILURE() << "parsed: " << message;
    } catch (const ParameterError& e) {
      EXPECT_NE(std::string(e.what()).find(message), std::string::npos) << e.what();
    }
  };
  const auto refused = [&](const json& list, const std::string& message) {
    const json bad = {{"positions", list}};
    requests::JsonFields f(bad);
    throws([&] { requests::parse_positions(f, two); }, message);
  };
  refused({1, 2, 3},
          "\"positions\" must hold 3 numbers (x, y, z) for each of the mesh's 2 vertices, 6 in "
          "all; got 3");
  refused({1, 2, 3, 4, 5, 6, 7}, "\"positions\" has 7 items, more than the 6 it may have");
  refused({1, 2, 3, 4, 5e300, 6}, "\"positions\": coordinate 1 of vertex 1 is 5e+300");
  const float nan[] = {1, 2, 3, 4, std::numeric_limits<float>::quiet_NaN(), 6};
  const std::string nan_bytes(reinterpret_cast<const char*>(nan), sizeof nan);
  throws([&] { requests::positions_from_float32(nan_bytes, two, "the part"); },
         "the part: coordinate 1 of vertex 1 is");
  throws([&] { requests::positions_from_float32(bytes.substr(1), two, "the part"); },
         "the part must be float32 values (4 bytes each), got 23 bytes");
}

TEST(Requests, ABaseIsAResultIdAndNotGivenWithPositions) {
  const json empty = json::object();
  requests::JsonFields none(empty);
  EXPECT_FALSE(requests::parse_base(none).has_value());
  const std::string id = "0123456789abcdef0123456789abcdef";
  const json body = {{"base", id}};
  requests::JsonFields fields(body);
  EXPECT_EQ(requests::parse_base(fields), id);
  const auto message = [](const json& bad) {
    requests::JsonFields f(bad);
    try {
      requests::parse_base(f);
    } catch (const ParameterError& e) {
      return std::string(e.what());
    }
    return std::string("parsed");
  };
  for (const json& bad : {json(id.substr(1)), json("0123456789ABCDEF0123456789ABCDEF"), json("x")})
    EXPECT_EQ(message({{"base", bad}}).find("\"base\" must be the id of a result"), 0u) << bad;
  EXPECT_EQ(message({{"base", 7}}), "\"base\" must be a string");
  EXPECT_EQ(message({{"base", id}, {"positions", {1, 2, 3}}}),
            "the start shape is given twice, as \"base\" and as \"positions\": send one");
}

TEST(Requests, WeldIsExactOffOrABoundedTolerance) {
  using Mode = WeldOptions::Mode;
  EXPECT_EQ(requests::parse_weld("exact", "weld").mode, Mode::exact);
  EXPECT_EQ(requests::parse_weld("off", "weld").mode, Mode::off);
  EXPECT_EQ(requests::parse_weld("0", "weld").mode, Mode::exact);
  const WeldOptions near = requests::parse_weld("1e-4", "weld");
  EXPECT_EQ(near.mode, Mode::tolerance);
  EXPECT_EQ(near.tolerance, 1e-4);
  EXPECT_EQ(requests::weld_text(near), "1e-04");
  EXPECT_EQ(requests::parse_weld(requests::weld_text(near), "weld").tolerance, 1e-4);
  EXPECT_EQ(requests::weld_text({}), "exact");
  EXPECT_EQ(requests::weld_text({Mode::off, 0}), "off");
  for (const char* bad : {"0.02", "-1e-9", "inf", "nan", "Exact", ""})
    EXPECT_THROW(requests::parse_weld(bad, "--weld"), ParameterError) << bad;
}

}  // namespace
}  // namespace lapmesh
