// White-box tests of the block eigensolver (core/src/spectrum/block_krylov_schur.h): its shape.
#include <gtest/gtest.h>

#include "spectrum/block_krylov_schur.h"

namespace lapmesh {
namespace {

// Up to k = 100 the block is 4 vectors on meshes under 100,000 vertices and 8 on larger ones,
// whose factor and basis are streamed from memory (docs/eigenbasis.md); above k = 100 it is 8.
TEST(BlockKrylovSchur, TheBlockIsLargerOnLargeMeshes) {
  EXPECT_EQ(krylov_shape(100, 0, 49'971).block, 4);
  EXPECT_EQ(krylov_shape(100, 0, 99'999).block, 4);
  EXPECT_EQ(krylov_shape(100, 0, 100'000).block, 8);
  EXPECT_EQ(krylov_shape(100, 0, 799'506).block, 8);
  EXPECT_EQ(krylov_shape(50, 0, 139'122).block, 8);
  EXPECT_EQ(krylov_shape(200, 0, 49'971).block, 8);
  // The basis stays m = k + k / 4, a multiple of b.
  EXPECT_EQ(krylov_shape(100, 0, 49'971).basis, 124);
  EXPECT_EQ(krylov_shape(100, 0, 799'506).basis, 120);
}

}  // namespace
}  // namespace lapmesh
