#include "server/cache.h"

namespace lapmesh::server {

std::shared_ptr<const void> Cache::find(const std::string& key) {
  std::lock_guard lock(mutex_);
  auto it = by_key_.find(key);
  if (it == by_key_.end()) {
    ++misses_;
    return nullptr;
  }
  ++hits_;
  lru_.splice(lru_.begin(), lru_, it->second);
  return it->second->value;
}

void Cache::erase(std::list<Entry>::iterator it) {
  bytes_ -= it->bytes;
  by_key_.erase(it->key);
  lru_.erase(it);
}

void Cache::insert(const std::string& key, std::shared_ptr<const void> value, std::size_t bytes) {
  std::lock_guard lock(mutex_);
  if (auto it = by_key_.find(key); it != by_key_.end()) erase(it->second);
  lru_.push_front(Entry{key, std::move(value), bytes});
  by_key_[key] = lru_.begin();
  bytes_ += bytes;
  evict_over_budget();
}

void Cache::evict_over_budget() {
  while (bytes_ > budget_ && lru_.size() > 1) {
    erase(std::prev(lru_.end()));
    ++evictions_;
  }
}

void Cache::update(const std::string& key, const void* value, std::size_t bytes) {
  std::lock_guard lock(mutex_);
  auto it = by_key_.find(key);
  if (it == by_key_.end() || it->second->value.get() != value) return;
  bytes_ = bytes_ - it->second->bytes + bytes;
  it->second->bytes = bytes;
  evict_over_budget();
}

void Cache::erase_prefix(const std::string& prefix) {
  std::lock_guard lock(mutex_);
  for (auto it = lru_.begin(); it != lru_.end();) {
    auto next = std::next(it);
    if (it->key.rfind(prefix, 0) == 0) erase(it);
    it = next;
  }
}

CacheStats Cache::stats() const {
  std::lock_guard lock(mutex_);
  return {bytes_, budget_, lru_.size(), hits_, misses_, evictions_};
}

}  // namespace lapmesh::server
