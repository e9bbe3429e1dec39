#include <gtest/gtest.h>

#include "uvbrush/process_tuning.h"

int main(int argc, char** argv) {
  uvbrush::tune_allocator_for_factorizations();
  ::testing::InitGoogleTest(&argc, argv);
  return RUN_ALL_TESTS();
}
