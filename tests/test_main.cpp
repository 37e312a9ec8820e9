// The tests run with the process tuning lapmesh's own main applies (lapmesh/tuning.h).
#include <gtest/gtest.h>

#include "lapmesh/tuning.h"

int main(int argc, char** argv) {
  lapmesh::tune_process();
  testing::InitGoogleTest(&argc, argv);
  return RUN_ALL_TESTS();
}
