#include "server/net/client_watch.h"

#include <mutex>

#include "server/net/connection.h"
#include "server/net/request_context.h"

namespace lapmesh::server {

DisconnectWatch::DisconnectWatch(std::atomic<bool>* flag)
    : context_(net::RequestContext::current()) {
  if (!context_) return;
  net::Connection& connection = context_->connection();
  std::lock_guard lock(connection.watch_mutex);
  connection.watch_flag = flag;
  if (connection.client_left) flag->store(true);
}

DisconnectWatch::~DisconnectWatch() {
  if (!context_) return;
  net::Connection& connection = context_->connection();
  std::lock_guard lock(connection.watch_mutex);
  connection.watch_flag = nullptr;
}

bool DisconnectWatch::client_left() const {
  if (!context_) return false;
  net::Connection& connection = context_->connection();
  std::lock_guard lock(connection.watch_mutex);
  return connection.client_left;
}

WorkSlotYield::WorkSlotYield()
    : context_(net::RequestContext::current()),
      yielded_(context_ && context_->holds(net::Slot::work)) {
  if (yielded_) context_->release(net::Slot::work);
}

WorkSlotYield::~WorkSlotYield() {
  if (yielded_) context_->acquire(net::Slot::work);
}

}  // namespace lapmesh::server
