#include <cstdio>
#include <sstream>
#include <string>
#include <vector>

#include "lapmesh/arap.h"
#include "lapmesh/editing.h"
#include "lapmesh/error.h"
#include "lapmesh/io/read_mesh.h"
#include "lapmesh/io/write_mesh.h"
#include "cli/commands.h"

namespace lapmesh::commands {
namespace {

std::vector<int> read_vertex_ids(const std::string& path) {
  std::istringstream in(read_file_bytes(path));
  std::vector<int> ids;
  std::string token;
  while (in >> token) ids.push_back(cli::parse_int(token, path + ": vertex id"));
  return ids;
}

// "V:X,Y,Z"
void parse_handle(const std::string& text, std::vector<int>& ids, std::vector<Eigen::RowVector3d>& targets) {
  const size_t colon = text.find(':');
  const size_t comma1 = text.find(',', colon + 1);
  const size_t comma2 = comma1 == std::string::npos ? comma1 : text.find(',', comma1 + 1);
  if (colon == std::string::npos || comma2 == std::string::npos || text.find(',', comma2 + 1) != std::string::npos)
    throw ParameterError("--handle: expected V:X,Y,Z, got '" + text + "'");
  ids.push_back(cli::parse_int(text.substr(0, colon), "--handle vertex id"));
  targets.emplace_back(cli::parse_double(text.substr(colon + 1, comma1 - colon - 1), "--handle X"),
                       cli::parse_double(text.substr(comma1 + 1, comma2 - comma1 - 1), "--handle Y"),
                       cli::parse_double(text.substr(comma2 + 1), "--handle Z"));
}

// "AXIS:RATE", AXIS one of x, y, z.
StretchSetup parse_stretch(const Mesh& mesh, const std::string& text) {
  const std::string axes = "xyz";
  if (text.size() < 3 || text[1] != ':' || axes.find(text[0]) == std::string::npos)
    throw ParameterError("--stretch: expected AXIS:RATE with AXIS x, y or z, got '" + text + "'");
  return stretch_setup(mesh, static_cast<int>(axes.find(text[0])),
                       cli::parse_double(text.substr(2), "--stretch rate"));
}

}  // namespace

int edit(cli::Args& args) {
  const std::string method = args.option("--method").value_or("laplacian");
  if (method != "laplacian" && method != "arap")
    throw ParameterError("unknown --method '" + method + "' (expected laplacian or arap)");
  const auto laplacian_name = args.option("--laplacian");
  const LaplacianKind kind = parse_laplacian_kind(laplacian_name.value_or("cotan"));
  if (method == "arap" && kind != LaplacianKind::cotan)
    throw ParameterError("--method arap uses cotangent weights; --laplacian graph is for --method laplacian");
  const auto iterations = args.int_option("--iterations");
  if (iterations && method != "arap") throw ParameterError("--iterations applies to --method arap only");
  const auto stretch = args.option("--stretch");
  const auto roi_center = args.int_option("--roi-center");
  const auto roi_radius = args.double_option("--roi-radius");
  const auto roi_file = args.option("--roi-file");
  const auto anchors_file = args.option("--anchors-file");
  const std::vector<std::string> handle_texts = args.repeated_option("--handle");
  const auto out = args.option("--out");
  if (!out) throw ParameterError("--out OUT is required");
  const std::string path = args.positionals({"MESH"})[0];

  EditRegion region;
  Eigen::MatrixX3d targets;
  Mesh mesh = cli::load_mesh(path).mesh;
  if (stretch) {
    if (roi_center || roi_radius || roi_file || anchors_file || !handle_texts.empty())
      throw ParameterError("--stretch chooses the ROI, anchor and handle itself: drop --roi-*, "
                           "--anchors-file and --handle");
    StretchSetup setup = parse_stretch(mesh, *stretch);
    region = std::move(setup.region);
    targets = setup.handle_targets;
  } else {
    if (roi_file && (roi_center || roi_radius))
      throw ParameterError("give either --roi-file or --roi-center with --roi-radius, not both");
    if (!roi_file && !(roi_center && roi_radius))
      throw ParameterError("the ROI is needed: --roi-center V --roi-radius R, or --roi-file IDS.txt");
    if (handle_texts.empty()) throw ParameterError("at least one --handle V:X,Y,Z is needed");
    std::vector<Eigen::RowVector3d> rows;
    for (const std::string& text : handle_texts) parse_handle(text, region.handles, rows);
    targets.resize(static_cast<Eigen::Index>(rows.size()), 3);
    for (size_t i = 0; i < rows.size(); ++i) targets.row(static_cast<Eigen::Index>(i)) = rows[i];
    region.roi = roi_file ? read_vertex_ids(*roi_file) : vertices_within_distance(mesh, *roi_center, *roi_radius);
    if (anchors_file) region.anchors = read_vertex_ids(*anchors_file);
  }

  if (method == "laplacian") {
    const LaplacianEditor editor(mesh, kind, region);
    mesh.positions = editor.solve(targets);
    std::fprintf(stderr, "Laplacian editing (%s): %d free vertices\n", to_string(kind), editor.free_vertex_count());
  } else {
    ArapEditor editor(mesh, region);
    ArapOptions options;
    if (iterations) options.max_iterations = *iterations;
    const ArapResult result = editor.solve(targets, options);
    mesh.positions = result.positions;
    std::fprintf(stderr, "ARAP: %d free vertices, %d iteration(s)%s, energy %.6g -> %.6g (before the last step)\n",
                 editor.free_vertex_count(), result.iterations, result.converged ? ", converged" : "",
                 result.energies.empty() ? 0.0 : result.energies.front(),
                 result.energies.empty() ? 0.0 : result.energies.back());
  }
  mesh.normals.resize(0, 3);  // the rest shape's normals no longer fit
  write_mesh_file(mesh, *out);
  std::fprintf(stderr, "wrote %s (%d vertices, %d faces)\n", out->c_str(), mesh.vertex_count(), mesh.face_count());
  return 0;
}

}  // namespace lapmesh::commands
