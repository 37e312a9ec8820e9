#pragma once
// What the routing layer (server/http/) knows of the transport answering a request: the slots
// the request holds, whether its connection closes after the answer, when it began. One per
// request, made by HttpServer on the worker thread answering it and handed to what routes a
// request (http/router.h, http/hooks.h, http/framing.h) instead of static functions reaching
// into the transport's thread-locals.
#include <chrono>

#include "server/net/connection_threads.h"

namespace lapmesh::server::net {

struct Connection;

class RequestContext {
 public:
  using Clock = std::chrono::steady_clock;

  // For the request `connection` is sending now; `pool` holds the slots. Current on this thread
  // (current()) until it is destroyed, which gives back the slots still held.
  RequestContext(Connection& connection, ConnectionThreads& pool);
  ~RequestContext();
  RequestContext(const RequestContext&) = delete;
  RequestContext& operator=(const RequestContext&) = delete;

  // Takes a slot of this kind, waiting for one up to `patience`; false if none came free by
  // then, true at once if this request holds one already.
  bool acquire(Slot slot, Clock::duration patience = Clock::duration::max());
  // Gives it back (nothing if not held).
  void release(Slot slot);
  bool holds(Slot slot) const { return held_[static_cast<int>(slot)]; }

  // The connection closes after this answer (a request whose body cannot be framed safely).
  void close_after_answer();
  // Routing began now (the pre-routing hook): answers made outside a route time from here.
  void begin_routing() { routing_started_ = Clock::now(); }
  // Seconds since routing began; since the request began to arrive before that.
  double seconds_since_routing() const;

  Connection& connection() { return connection_; }

  // The context of the request this thread is answering, null outside one. For what cannot be
  // handed one: httplib's callbacks take it here once, at their entry (http/router.cpp,
  // http/hooks.cpp), and the watches deep inside the service take it here (client_watch.h).
  static RequestContext* current();

 private:
  Connection& connection_;
  ConnectionThreads& pool_;
  bool held_[2] = {false, false};
  Clock::time_point routing_started_;
  RequestContext* outer_;  // current() before this one (none: one request per thread at a time)
};

}  // namespace lapmesh::server::net
