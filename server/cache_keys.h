#pragma once
// The keys of what the service keeps per mesh, built here only: the cache's (each starts with
// the kind of value it names, which is what makes Cache's cast safe, then the mesh id), the
// spectrum jobs' (identical requests share a job) and the partial spectra's. Every key of mesh
// ID starts with one of prefixes_of(ID), so that deleting a mesh finds them all. Keys live only
// in memory; the data dir's file names are the store's (store.h).
#include <string>
#include <vector>

#include "lapmesh/laplacian.h"
#include "lapmesh/mass.h"
#include "requests/requests.h"

namespace lapmesh::server::keys {

// "mesh/ID": the cleaned mesh.
std::string mesh(const std::string& id);
// "ops/ID/cotan.voronoi" (operator_name): L and M.
std::string operators(const std::string& id, LaplacianKind laplacian, MassKind mass);
// "ops/ID/arap": the weights every ARAP editing session of the mesh reads (lapmesh/arap.h).
std::string arap_weights(const std::string& id);
// Spectra are named by spectrum_name (service.h): "cotan.voronoi" for a float64 basis, and
// "float32.cotan.voronoi" for a float32 one (basis_precision), so that the two are cached, computed
// and stored apart and neither name is a prefix of the other's keys.
// "spectrum/ID/cotan.voronoi": the largest complete spectrum.
std::string spectrum(const std::string& id, LaplacianKind laplacian, MassKind mass,
                     BasisPrecision precision = BasisPrecision::float64);
// "spectrum/ID/cotan.voronoi/20": the job computing k pairs.
std::string spectrum_job(const std::string& id, LaplacianKind laplacian, MassKind mass,
                         BasisPrecision precision, int k);
// "ID/cotan.voronoi": the pairs a running job has locked (the service's partial spectra).
std::string partial_spectrum(const std::string& id, LaplacianKind laplacian, MassKind mass,
                             BasisPrecision precision = BasisPrecision::float64);
// "edit/ID/roi/CENTER/RADIUS": an ROI ball's vertices, the radius in hexadecimal (exact, unlike
// a decimal).
std::string roi_ball(const std::string& id, const requests::RoiBall& ball);
// "edit/ID/SOLVER/HASH": an editing session of a solver ("arap" or the Laplacian's name), named
// by what its factorisation depends on (the ROI's digest, the anchors in any order, the handle
// vertices in order), hashed to stay short.
std::string edit_session(const std::string& id, const std::string& solver,
                         const std::string& roi_digest, std::vector<int> anchors,
                         const std::vector<int>& handles);
// "SESSION/drag/HASH": an ARAP drag's warm start, under its session's key (so that deleting the
// mesh takes it along).
std::string drag(const std::string& session, const std::string& name);

// "result/ID/RESULT": positions held as a result later requests can name ("keep", "base").
std::string result(const std::string& id, const std::string& result);

// The prefixes of every cache key of mesh ID: "mesh/ID", "ops/ID", "spectrum/ID", "edit/ID",
// "result/ID".
std::vector<std::string> prefixes_of(const std::string& id);
// "spectrum/ID/": the prefix of mesh ID's spectrum jobs.
std::string jobs_prefix(const std::string& id);

}  // namespace lapmesh::server::keys
