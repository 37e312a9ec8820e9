// The keys of the service's cache, job queue and partial spectra (server/cache_keys.h): the exact
// strings every earlier version built by hand, so that nothing cached or queued under one is
// looked up under another, and a mesh's delete finds all of its entries.
#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "server/cache_keys.h"

namespace lapmesh::server {
namespace {

const std::string kId = "0123456789abcdef0123456789abcdef";

TEST(CacheKeys, AreTheStringsTheServiceHasAlwaysUsed) {
  EXPECT_EQ(keys::mesh(kId), "mesh/" + kId);
  EXPECT_EQ(keys::operators(kId, LaplacianKind::cotan, MassKind::voronoi),
            "ops/" + kId + "/cotan.voronoi");
  EXPECT_EQ(keys::operators(kId, LaplacianKind::graph, MassKind::voronoi), "ops/" + kId + "/graph");
  EXPECT_EQ(keys::operators(kId, LaplacianKind::robust, MassKind::voronoi),
            "ops/" + kId + "/robust.barycentric");
  EXPECT_EQ(keys::spectrum(kId, LaplacianKind::cotan, MassKind::barycentric),
            "spectrum/" + kId + "/cotan.barycentric");
  EXPECT_EQ(keys::spectrum_job(kId, LaplacianKind::graph, MassKind::barycentric,
                               BasisPrecision::float64, 20),
            "spectrum/" + kId + "/graph/20");
  EXPECT_EQ(keys::partial_spectrum(kId, LaplacianKind::cotan, MassKind::voronoi),
            kId + "/cotan.voronoi");
  // A float32 basis (basis_precision) is another entry, job and partial spectrum, and no key of
  // one precision is a prefix of the other's (complete_spectrum erases by prefix).
  const std::string single =
      keys::spectrum(kId, LaplacianKind::cotan, MassKind::voronoi, BasisPrecision::float32);
  EXPECT_EQ(single, "spectrum/" + kId + "/float32.cotan.voronoi");
  EXPECT_NE(single.rfind(keys::spectrum(kId, LaplacianKind::cotan, MassKind::voronoi), 0), 0u);
  EXPECT_EQ(
      keys::spectrum_job(kId, LaplacianKind::graph, MassKind::voronoi, BasisPrecision::float32, 20),
      "spectrum/" + kId + "/float32.graph/20");
  EXPECT_EQ(keys::partial_spectrum(kId, LaplacianKind::robust, MassKind::voronoi,
                                   BasisPrecision::float32),
            kId + "/float32.robust.barycentric");
  EXPECT_EQ(keys::roi_ball(kId, {.center = 12, .radius = 0.1}),
            "edit/" + kId + "/roi/12/0x1.999999999999ap-4");
  EXPECT_EQ(keys::roi_ball(kId, {.center = 0, .radius = 0}), "edit/" + kId + "/roi/0/0x0p+0");
  // The session: SHA-256 (first 128 bits, hex) of
  // {"anchors":[1,4,9],"handles":[7,3],"roi":"0123456789abcdef0123456789abcdef"}, computed
  // outside the project; anchors in any order are one session, handles keep their order.
  const std::string session = "edit/" + kId + "/arap/b9b67aead85c6639ec725c2ec12c15bb";
  EXPECT_EQ(keys::edit_session(kId, "arap", kId, {9, 1, 4}, {7, 3}), session);
  EXPECT_NE(keys::edit_session(kId, "arap", kId, {9, 1, 4}, {3, 7}), session);
  EXPECT_NE(keys::edit_session(kId, "cotan", kId, {9, 1, 4}, {7, 3}), session);
  // SHA-256 of "frame-1", the same way.
  EXPECT_EQ(keys::drag(session, "frame-1"), session + "/drag/0e13daeeced75fbfad26d8265b0d826d");
}

TEST(CacheKeys, EveryKeyOfAMeshHasOneOfItsPrefixes) {
  const std::vector<std::string> prefixes = keys::prefixes_of(kId);
  const std::string session = keys::edit_session(kId, "cotan", kId, {}, {1});
  for (const std::string& key :
       {keys::mesh(kId), keys::operators(kId, LaplacianKind::graph, MassKind::voronoi),
        keys::spectrum(kId, LaplacianKind::cotan, MassKind::voronoi),
        keys::spectrum(kId, LaplacianKind::cotan, MassKind::voronoi, BasisPrecision::float32),
        keys::roi_ball(kId, {.center = 1, .radius = 2}), session, keys::drag(session, "d"),
        keys::result(kId, kId)}) {
    int matches = 0;
    for (const std::string& prefix : prefixes) matches += key.rfind(prefix, 0) == 0;
    EXPECT_EQ(matches, 1) << key;
  }
  const std::string other = "fedcba9876543210fedcba9876543210";
  for (const std::string& prefix : prefixes) {
    EXPECT_NE(keys::mesh(other).rfind(prefix, 0), 0u);
    EXPECT_NE(keys::spectrum(other, LaplacianKind::graph, MassKind::voronoi).rfind(prefix, 0), 0u);
  }
  EXPECT_EQ(keys::jobs_prefix(kId), "spectrum/" + kId + "/");
  EXPECT_EQ(
      keys::spectrum_job(kId, LaplacianKind::graph, MassKind::voronoi, BasisPrecision::float32, 3)
          .rfind(keys::jobs_prefix(kId), 0),
      0u);
}

}  // namespace
}  // namespace lapmesh::server
