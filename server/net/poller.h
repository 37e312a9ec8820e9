#pragma once
#include <sys/epoll.h>

#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <string_view>
#include <thread>
#include <unordered_map>
#include <vector>

#include "server/net/connection.h"

namespace lapmesh::server {
struct ErrorCode;
}

namespace lapmesh::server::net {

class ConnectionThreads;

// The thread that holds every connection no worker is answering (http_server.h). It alone
// creates, reads while waiting, and destroys connections; workers hand them back through a queue.
// Level-triggered epoll: a waiting connection is watched for input, a busy one (one-shot) for the
// client closing, a closing one for what it still sends.
class ConnectionPoller {
 public:
  // `serve` answers a connection whose request header is complete, on a worker thread; on a
  // reserved one (its last argument true) for a request `reserved` says is a probe (given the
  // whole request header).
  ConnectionPoller(const ConnectionLimits& limits,
                   std::function<void(Connection&, ConnectionThreads&, bool reserved)> serve,
                   std::function<bool(std::string_view header)> reserved);
  // Closes every connection left; no worker may hold one (the pool has shut down).
  ~ConnectionPoller();

  // From any thread: a new connection.
  void adopt(int fd);
  // From the worker that answered it.
  void give_back(Connection& connection);
  // The pool requests are dispatched to, from its creation until it begins to shut down. Once
  // detached, nothing is dispatched: the server is stopping, and connections close.
  void attach(ConnectionThreads* pool);
  void detach();

 private:
  void wake();

  void run();

  void watch(Connection& c, std::uint32_t events, int operation = EPOLL_CTL_MOD);

  void add(int fd, bool stopping);

  // At the connection limit, the connection that has waited longest makes room: idle (new, or
  // between requests) or with half a header. Idle ones alone yielded before, and a flood of
  // connections that each sent a byte of a request line (reopened before their header deadline)
  // filled the table; a client sends its header at once, so a new client is the last to yield.
  bool evict_longest_waiting();

  void on_event(Connection& c, std::uint32_t events);

  // Reads what a waiting connection has sent; dispatches it once its request header is whole.
  void receive_header(Connection& c);

  // What the buffered bytes of a waiting connection call for: a whole header is dispatched, one
  // over the limit (whole or not) is a 431. False while the header is incomplete and in bounds.
  bool take_up(Connection& c);

  void dispatch(Connection& c);

  void after_answer(Connection& c, bool stopping);

  // A lingering close: the sending side is shut, then what the client still sends (the rest of a
  // refused body) is read and dropped until it closes too, for at most the linger time. Closed
  // with unread bytes, the socket would be reset and a client still sending would lose the answer.
  void close_gracefully(Connection& c);

  // For a request refused before any worker saw it: the answer is small and sent without waiting
  // (what the socket does not take at once is dropped), then the connection closes.
  void answer_and_close(Connection& c, const ErrorCode& error, const char* reason,
                        const std::string& message);

  void destroy(Connection& c);

  // Deadlines, checked on every turn: an idle connection closes, a header still incomplete is a
  // 408, a lingering close ends. Once stopping, idle connections close at once.
  void expire(Clock::time_point now, bool stopping);

  const ConnectionLimits limits_;
  const std::function<void(Connection&, ConnectionThreads&, bool reserved)> serve_;
  const std::function<bool(std::string_view header)> reserved_;
  int epoll_ = -1, wake_fd_ = -1;
  // The poller thread's alone.
  std::unordered_map<Connection*, std::unique_ptr<Connection>> connections_;

  std::mutex mutex_;  // guards what follows
  std::vector<int> adopted_;
  std::vector<Connection*> returned_;
  ConnectionThreads* pool_ = nullptr;
  bool stopping_ = false, exiting_ = false;

  std::thread thread_;  // last: it uses the members above
};

}  // namespace lapmesh::server::net
