#pragma once
// What the service sees of the connection answering its request (processing.cpp, service.cpp):
// both act on the request this thread is answering (net::RequestContext::current()), and do
// nothing outside one (a job's thread, the command line).
#include <atomic>

namespace lapmesh::server {

namespace net {
class RequestContext;
}

// Stops work nobody will read: while a DisconnectWatch lives on the thread answering a request,
// its flag is raised if that request's client closes the connection (a FIN or a reset after
// the request was taken up; the poller watches the socket). Like nginx, it takes a client that
// shuts only its sending side while waiting for the answer for gone: HTTP clients keep it open
// until they have the answer.
class DisconnectWatch {
 public:
  // `flag` must outlive the watch.
  explicit DisconnectWatch(std::atomic<bool>* flag);
  ~DisconnectWatch();
  DisconnectWatch(const DisconnectWatch&) = delete;
  DisconnectWatch& operator=(const DisconnectWatch&) = delete;
  // The client left while the watch lived (or before).
  bool client_left() const;

 private:
  net::RequestContext* context_;
};

// While one lives on the thread answering a request, that request holds no work slot
// (net/connection_threads.h); it takes one again when it ends. For a request waiting for another
// (a frame of an ARAP drag for the frame before it), which must not keep a slot from requests
// that compute. Without a slot held it does nothing.
class WorkSlotYield {
 public:
  WorkSlotYield();
  ~WorkSlotYield();
  WorkSlotYield(const WorkSlotYield&) = delete;
  WorkSlotYield& operator=(const WorkSlotYield&) = delete;

 private:
  net::RequestContext* context_;
  bool yielded_;
};

}  // namespace lapmesh::server
