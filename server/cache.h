#pragma once
// An in-memory LRU cache with a byte budget, for everything the server can recompute or reload:
// cleaned meshes, operators, eigenbases, factorisations. Values are immutable and shared, so an
// entry evicted while a request uses it stays alive until that request ends. After an insert the
// cache holds at most the budget, or a single entry when that one alone is larger.
#include <cstddef>
#include <cstdint>
#include <list>
#include <memory>
#include <mutex>
#include <string>
#include <unordered_map>

namespace lapmesh::server {

struct CacheStats {
  std::size_t bytes = 0, budget = 0, entries = 0;
  std::uint64_t hits = 0, misses = 0, evictions = 0;
};

class Cache {
 public:
  explicit Cache(std::size_t budget_bytes) : budget_(budget_bytes) {}

  // Keys start with the value's type ("mesh/", "ops/", ...), which is what makes the cast safe.
  template <class T>
  std::shared_ptr<const T> get(const std::string& key) {
    return std::static_pointer_cast<const T>(find(key));
  }
  template <class T>
  void put(const std::string& key, std::shared_ptr<const T> value, std::size_t bytes) {
    insert(key, std::static_pointer_cast<const void>(std::move(value)), bytes);
  }
  // Charges `bytes` for the entry under `key` while it still holds `value` (what a value holds
  // once used: a session's solve workspaces), evicting as an insert does.
  template <class T>
  void recharge(const std::string& key, const std::shared_ptr<const T>& value, std::size_t bytes) {
    update(key, value.get(), bytes);
  }
  // Drops every entry whose key starts with the prefix (a deleted mesh's data).
  void erase_prefix(const std::string& prefix);
  CacheStats stats() const;

 private:
  struct Entry {
    std::string key;
    std::shared_ptr<const void> value;
    std::size_t bytes;
  };
  std::shared_ptr<const void> find(const std::string& key);
  void insert(const std::string& key, std::shared_ptr<const void> value, std::size_t bytes);
  void update(const std::string& key, const void* value, std::size_t bytes);
  void erase(std::list<Entry>::iterator it);
  void evict_over_budget();  // with mutex_ held

  mutable std::mutex mutex_;
  std::size_t budget_;
  std::size_t bytes_ = 0;
  std::uint64_t hits_ = 0, misses_ = 0, evictions_ = 0;
  std::list<Entry> lru_;  // most recent first
  std::unordered_map<std::string, std::list<Entry>::iterator> by_key_;
};

}  // namespace lapmesh::server
