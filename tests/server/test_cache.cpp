// The server's LRU cache: its budget and eviction rules, on their own (the HTTP tests only reach
// them through memory pressure).
#include <gtest/gtest.h>

#include <memory>
#include <string>

#include "server/cache.h"

namespace lapmesh::server {
namespace {

std::shared_ptr<const int> value(int v) { return std::make_shared<const int>(v); }

TEST(Cache, EvictsTheLeastRecentlyUsedEntryFirst) {
  Cache cache(100);
  cache.put<int>("a", value(1), 40);
  cache.put<int>("b", value(2), 40);
  ASSERT_NE(cache.get<int>("a"), nullptr);  // a is now more recent than b
  cache.put<int>("c", value(3), 40);        // 120 > 100: one entry must go
  EXPECT_EQ(cache.get<int>("b"), nullptr);
  ASSERT_NE(cache.get<int>("a"), nullptr);
  ASSERT_NE(cache.get<int>("c"), nullptr);
  EXPECT_EQ(*cache.get<int>("c"), 3);
  const CacheStats stats = cache.stats();
  EXPECT_EQ(stats.bytes, 80u);
  EXPECT_EQ(stats.entries, 2u);
  EXPECT_EQ(stats.evictions, 1u);
  EXPECT_EQ(stats.budget, 100u);
}

TEST(Cache, NeverHoldsMoreThanItsBudgetExceptOneLargeEntryAlone) {
  Cache cache(100);
  cache.put<int>("small", value(1), 30);
  cache.put<int>("huge", value(2), 500);  // larger than the whole budget: kept, alone
  EXPECT_EQ(cache.get<int>("small"), nullptr);
  ASSERT_NE(cache.get<int>("huge"), nullptr);
  EXPECT_EQ(cache.stats().entries, 1u);
  EXPECT_EQ(cache.stats().bytes, 500u);
  cache.put<int>("next", value(3), 10);  // the huge one is now the least recent and goes
  EXPECT_EQ(cache.get<int>("huge"), nullptr);
  EXPECT_EQ(cache.stats().bytes, 10u);
  for (int i = 0; i < 50; ++i) {
    std::string key = "k";  // appended: GCC 12 warns -Wrestrict (falsely) on "k" + std::string
    key += std::to_string(i);
    cache.put<int>(key, value(i), 7);
    EXPECT_LE(cache.stats().bytes, 100u);
  }
}

TEST(Cache, ReplacingAKeyCountsItsBytesOnce) {
  Cache cache(100);
  cache.put<int>("a", value(1), 60);
  cache.put<int>("a", value(2), 60);
  EXPECT_EQ(cache.stats().bytes, 60u);
  EXPECT_EQ(cache.stats().entries, 1u);
  EXPECT_EQ(cache.stats().evictions, 0u);
  EXPECT_EQ(*cache.get<int>("a"), 2);
}

TEST(Cache, ErasePrefixDropsExactlyTheMatchingKeys) {
  Cache cache(1000);
  for (const char* key : {"spectrum/A/cotan", "spectrum/A/graph", "spectrum/AB/cotan", "mesh/A"})
    cache.put<int>(key, value(0), 10);
  cache.erase_prefix("spectrum/A/");
  EXPECT_EQ(cache.get<int>("spectrum/A/cotan"), nullptr);
  EXPECT_EQ(cache.get<int>("spectrum/A/graph"), nullptr);
  EXPECT_NE(cache.get<int>("spectrum/AB/cotan"), nullptr);
  EXPECT_NE(cache.get<int>("mesh/A"), nullptr);
  EXPECT_EQ(cache.stats().bytes, 20u);
}

TEST(Cache, AnEvictedValueStaysAliveWhileARequestHoldsIt) {
  Cache cache(10);
  cache.put<std::string>("a", std::make_shared<const std::string>("still here"), 10);
  const auto held = cache.get<std::string>("a");
  cache.put<int>("b", value(1), 10);
  EXPECT_EQ(cache.get<std::string>("a"), nullptr);
  ASSERT_NE(held, nullptr);
  EXPECT_EQ(*held, "still here");
}

TEST(Cache, CountsHitsAndMisses) {
  Cache cache(100);
  cache.put<int>("a", value(1), 1);
  cache.get<int>("a");
  cache.get<int>("a");
  cache.get<int>("missing");
  EXPECT_EQ(cache.stats().hits, 2u);
  EXPECT_EQ(cache.stats().misses, 1u);
}

TEST(Cache, RechargesAnEntryStillHoldingItsValueAndEvictsToTheBudget) {
  Cache cache(100);
  const auto session = value(1);
  cache.put<int>("old", value(2), 30);
  cache.put<int>("session", session, 30);
  cache.recharge<int>("session", session, 60);  // what it holds after its first solve
  EXPECT_EQ(cache.stats().bytes, 90u);
  cache.recharge<int>("session", session, 80);  // 110 > 100: the older entry goes
  EXPECT_EQ(cache.get<int>("old"), nullptr);
  EXPECT_EQ(cache.stats().bytes, 80u);
  // Replaced under its key since: the new value's charge stays.
  cache.put<int>("session", value(3), 20);
  cache.recharge<int>("session", session, 70);
  EXPECT_EQ(cache.stats().bytes, 20u);
}

}  // namespace
}  // namespace lapmesh::server
