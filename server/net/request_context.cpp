#include "server/net/request_context.h"

#include "server/net/connection.h"

namespace lapmesh::server::net {
namespace {
thread_local RequestContext* current_context = nullptr;
}  // namespace

RequestContext::RequestContext(Connection& connection, ConnectionThreads& pool)
    : connection_(connection),
      pool_(pool),
      routing_started_(connection.started),
      outer_(current_context) {
  current_context = this;
}

RequestContext::~RequestContext() {
  release(Slot::large_body);
  release(Slot::work);
  current_context = outer_;
}

bool RequestContext::acquire(Slot slot, Clock::duration patience) {
  bool& held = held_[static_cast<int>(slot)];
  if (!held) held = pool_.acquire(slot, patience);
  return held;
}

void RequestContext::release(Slot slot) {
  bool& held = held_[static_cast<int>(slot)];
  if (held) pool_.release(slot);
  held = false;
}

void RequestContext::close_after_answer() { connection_.close = true; }

double RequestContext::seconds_since_routing() const {
  return std::chrono::duration<double>(Clock::now() - routing_started_).count();
}

RequestContext* RequestContext::current() { return current_context; }

}  // namespace lapmesh::server::net
