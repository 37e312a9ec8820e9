#pragma once
// How `lapmesh serve` treats connections (docs/http-api.md, "Reliability"). cpp-httplib serves each
// connection on one thread from accept to close, keep-alive included, so a client holding a
// connection without finishing a request held a thread, and enough of them (slowloris, idle
// keep-alive sockets) took every thread. Here one poller thread holds every connection that is
// not being answered: new ones, idle keep-alive ones, ones whose request header is still
// arriving, and ones being closed. A connection reaches a worker thread only once a whole
// request header has arrived, and goes back to the poller after its answer. While a request is
// worked on, the poller watches its connection for the client leaving (client_watch.h).
//
// server/net/ is that transport: connection.h (a connection, its limits, the header framing
// rule), poller.h, connection_threads.h (the worker threads and their slots),
// request_context.h (what a request's routing sees of it), client_watch.h.
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "server/net/connection.h"
#include "server/net/httplib.h"

namespace lapmesh::server::net {

class ConnectionPoller;
class ConnectionThreads;

// httplib's server with these limits and the listen queue settable (its own is fixed at 5).
// It serves each request with httplib's process_request on a stream of its own that keeps the
// bytes read past one request (pipelining), where httplib's loop lost them. Each request is
// answered with a RequestContext current on its thread.
class HttpServer : public httplib::Server {
 public:
  explicit HttpServer(const ConnectionLimits& limits = {});
  ~HttpServer() override;
  // Call after bind_to_port / bind_to_any_port. Linux applies a second listen() to the bound
  // socket as a new queue length.
  bool set_backlog(int backlog);
  // GET and HEAD of these paths (whatever their query) are answered on the reserved threads
  // (ConnectionLimits::reserved_threads), which take nothing else, so that they are answered while
  // every other thread is held: for the routes a monitor probes, which answer at once, need no
  // slot and read no body (a body sent to them is refused unread). A request pipelined after
  // one goes to the ordinary threads. Call before listening.
  void reserve_threads_for(std::vector<std::string> paths);

 private:
  bool process_and_close_socket(socket_t sock) override;
  // Answers the requests of a connection whose header is complete; the poller's dispatch.
  // `reserved`: on a reserved thread, which answers this one request only.
  void serve(Connection& connection, ConnectionThreads& pool, bool reserved);
  // Whether a whole request header asks for one of the paths of reserve_threads_for.
  bool is_probe(std::string_view header) const;

  ConnectionLimits limits_;
  std::vector<std::string> probe_paths_;
  std::unique_ptr<ConnectionPoller> poller_;
};

}  // namespace lapmesh::server::net
