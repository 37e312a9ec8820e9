// HttpServer: the one place that reaches into cpp-httplib's protected members (svr_sock_,
// keep_alive_max_count_, process_request, process_and_close_socket, new_task_queue);
// docs/architecture.md says what an httplib upgrade touches.
#include "server/net/http_server.h"

#include <linux/sockios.h>
#include <netdb.h>
#include <poll.h>
#include <sys/ioctl.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <cstdlib>
#include <optional>
#include <string>

#include "server/net/connection.h"
#include "server/net/connection_threads.h"
#include "server/net/poller.h"
#include "server/net/request_context.h"

namespace lapmesh::server::net {
namespace {

// poll() for one event, up to `milliseconds`: > 0 ready (or closed, or an error: the read or
// write that follows says which), 0 timed out.
int wait_for(int fd, short events, int milliseconds) {
  pollfd entry{fd, events, 0};
  int ready;
  do ready = ::poll(&entry, 1, std::max(milliseconds, 0));
  while (ready < 0 && errno == EINTR);
  return ready;
}

void address_of(int fd, bool peer, std::string& ip, int& port) {
  sockaddr_storage address{};
  socklen_t length = sizeof address;
  const int status = peer ? ::getpeername(fd, reinterpret_cast<sockaddr*>(&address), &length)
                          : ::getsockname(fd, reinterpret_cast<sockaddr*>(&address), &length);
  if (status != 0) return;
  std::array<char, NI_MAXHOST> host{};
  std::array<char, NI_MAXSERV> service{};
  if (::getnameinfo(reinterpret_cast<sockaddr*>(&address), length, host.data(), host.size(),
                    service.data(), service.size(), NI_NUMERICHOST | NI_NUMERICSERV) != 0)
    return;
  ip = host.data();
  port = std::atoi(service.data());
}

// A connection's byte stream for httplib's request parser: the bytes the poller or an earlier
// read buffered first, then the socket. Reads wait at most the read timeout.
class ConnectionStream final : public httplib::Stream {
 public:
  ConnectionStream(Connection& connection, const ConnectionLimits& limits)
      : connection_(connection), limits_(limits) {}

  bool is_readable() const override {
    return connection_.buffered() > 0 ||
           wait_for(connection_.fd, POLLIN, 1000 * limits_.read_timeout_seconds) > 0;
  }
  bool is_writable() const override {
    for (;;) {
      if (wait_for(connection_.fd, POLLOUT, 1000) > 0) return true;
      if (!client_keeps_taking()) return false;
    }
  }
  ssize_t read(char* ptr, size_t size) override {
    Connection& c = connection_;
    if (c.buffered() == 0) {
      if (!is_readable()) return -1;
      c.begin = c.end = 0;
      if (size >= c.buffer.size()) return receive(ptr, size);  // a large read needs no copy
      const ssize_t received = receive(c.buffer.data(), c.buffer.size());
      if (received <= 0) return received;
      c.end = static_cast<std::size_t>(received);
    }
    const std::size_t n = std::min(size, c.buffered());
    std::memcpy(ptr, c.buffer.data() + c.begin, n);
    c.begin += n;
    return static_cast<ssize_t>(n);
  }
  ssize_t write(const char* ptr, size_t size) override {
    if (unsent() == 0) window_start_.reset();  // the client has taken everything: caught up
    for (;;) {
      if (!is_writable()) return -1;
      // What fits now: a blocking send would wait for the whole of a large answer.
      ssize_t sent;
      do sent = ::send(connection_.fd, ptr, size, MSG_NOSIGNAL | MSG_DONTWAIT);
      while (sent < 0 && errno == EINTR);
      if (sent > 0) sent_ += static_cast<std::size_t>(sent);
      if (sent >= 0 || (errno != EAGAIN && errno != EWOULDBLOCK)) return sent;
    }
  }
  void get_remote_ip_and_port(std::string& ip, int& port) const override {
    address_of(connection_.fd, true, ip, port);
  }
  void get_local_ip_and_port(std::string& ip, int& port) const override {
    address_of(connection_.fd, false, ip, port);
  }
  socket_t socket() const override { return connection_.fd; }

 private:
  ssize_t receive(char* into, std::size_t size) {
    ssize_t received;
    do received = ::recv(connection_.fd, into, size, 0);
    while (received < 0 && errno == EINTR);
    return received;
  }

  // Bytes sent that the client has not acknowledged yet (SIOCOUTQ); 0 when unknown.
  std::size_t unsent() const {
    int queued = 0;
    return ::ioctl(connection_.fd, SIOCOUTQ, &queued) == 0 && queued > 0
               ? static_cast<std::size_t>(queued)
               : 0;
  }
  // The minimum rate of ConnectionLimits: false once the client has taken less than
  // min_send_rate bytes/s over a whole window while bytes were waiting for it.
  bool client_keeps_taking() const {
    const std::size_t queued = unsent();
    const std::size_t taken = sent_ > queued ? sent_ - queued : 0;
    const auto now = Clock::now();
    if (!window_start_) {
      window_start_ = now;
      window_taken_ = taken;
      return true;
    }
    const auto window = std::chrono::seconds(limits_.send_window_seconds);
    if (now - *window_start_ < window) return true;
    if (taken - window_taken_ < limits_.min_send_rate * limits_.send_window_seconds) return false;
    window_start_ = now;
    window_taken_ = taken;
    return true;
  }

  Connection& connection_;
  const ConnectionLimits& limits_;
  std::size_t sent_ = 0;  // bytes this stream sent
  // Where the current window of the minimum send rate began, and the bytes taken by then.
  mutable std::optional<Clock::time_point> window_start_;
  mutable std::size_t window_taken_ = 0;
};

}  // namespace

HttpServer::HttpServer(const ConnectionLimits& limits)
    : limits_(limits),
      poller_(std::make_unique<ConnectionPoller>(
          limits_,
          [this](Connection& connection, ConnectionThreads& pool, bool reserved) {
            serve(connection, pool, reserved);
          },
          [this](std::string_view header) { return is_probe(header); })) {
  new_task_queue = [this] {
    auto* pool =
        new ConnectionThreads(limits_.max_threads, limits_.reserved_threads, limits_.max_working,
                              limits_.max_large_bodies, [this] { poller_->detach(); });
    poller_->attach(pool);
    return pool;
  };
  // Small answers go out at once: with Nagle's algorithm and the client's delayed ACK every
  // keep-alive answer waited for the ACK timer.
  set_tcp_nodelay(true);
  set_read_timeout(limits.read_timeout_seconds);
  // httplib's socket timeout for sends (SO_SNDTIMEO): the stream sends without blocking and
  // applies the minimum rate itself.
  set_write_timeout(limits.send_window_seconds);
  // Only what httplib tells clients in Keep-Alive: timeout=; the poller keeps the deadlines.
  set_keep_alive_timeout(limits.keep_alive_seconds);
  set_keep_alive_max_count(10000);  // a slider or a benchmark keeps one connection busy
}

HttpServer::~HttpServer() = default;

bool HttpServer::set_backlog(int backlog) {
  const int socket = svr_sock_;
  return socket >= 0 && ::listen(socket, backlog) == 0;
}

void HttpServer::reserve_threads_for(std::vector<std::string> paths) {
  probe_paths_ = std::move(paths);
}

bool HttpServer::is_probe(std::string_view header) const {
  const std::string_view line = header.substr(0, header.find("\r\n"));
  const std::size_t method_end = line.find(' ');
  if (method_end == std::string_view::npos) return false;
  const std::string_view method = line.substr(0, method_end);
  if (method != "GET" && method != "HEAD") return false;
  std::string_view target = line.substr(method_end + 1);
  target = target.substr(0, target.find(' '));
  const std::string_view path = target.substr(0, target.find('?'));
  return std::find(probe_paths_.begin(), probe_paths_.end(), path) != probe_paths_.end();
}

// httplib's accept loop hands each new socket here, on its own thread (ConnectionThreads::enqueue):
// the poller takes it.
bool HttpServer::process_and_close_socket(socket_t sock) {
  poller_->adopt(sock);
  return true;
}

void HttpServer::serve(Connection& connection, ConnectionThreads& pool, bool reserved) {
  ConnectionStream stream(connection, limits_);
  for (;;) {
    const bool last = ++connection.requests >= keep_alive_max_count_ || svr_sock_ == INVALID_SOCKET;
    bool connection_closed = false;
    bool ok;
    {
      const RequestContext context(connection, pool);  // gives back its slots at the end
      ok = process_request(stream, last, connection_closed, nullptr);
    }
    if (!ok || connection_closed || last) connection.close = true;
    // A request pipelined after a probe may take long: the poller hands it to an ordinary thread.
    if (connection.close || reserved) break;
    connection.next_request();
    // Not whole, too large or malformed: the poller waits for the rest, or answers 431 or 400.
    if (header_state(connection, limits_) != HeaderState::complete) break;
    connection.started = Clock::now();  // pipelined: answered at once
  }
  poller_->give_back(connection);
}
}  // namespace lapmesh::server::net
