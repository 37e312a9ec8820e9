#include "server/http_server.h"

#include <netdb.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <cstring>
#include <system_error>

namespace lapmesh::server {
namespace {

using Clock = std::chrono::steady_clock;

// The pool this thread works for (null outside one), and whether its connection holds a slot.
thread_local ConnectionThreads* current_pool = nullptr;
thread_local bool holds_slot = false;

// What handlers may change about the connection this thread serves.
struct ConnectionState {
  bool in_header = false;  // reading a request line and header, before header_deadline
  Clock::time_point started, header_deadline;
  bool close = false;  // close after this answer
};
thread_local ConnectionState* current_connection = nullptr;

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

// One connection's byte stream for httplib's request parser, kept for the connection's life so
// that bytes read past one request (pipelining) start the next. Reads wait at most the read
// timeout, and while a header is read, no longer than its deadline.
class ConnectionStream final : public httplib::Stream {
 public:
  ConnectionStream(int fd, const ConnectionLimits& limits, const ConnectionState& state)
      : fd_(fd), limits_(limits), state_(state) {}

  bool has_buffered() const { return begin_ < end_; }

  bool is_readable() const override {
    return has_buffered() || wait_for(fd_, POLLIN, read_wait_milliseconds()) > 0;
  }
  bool is_writable() const override {
    return wait_for(fd_, POLLOUT, 1000 * limits_.write_timeout_seconds) > 0;
  }
  ssize_t read(char* ptr, size_t size) override {
    if (!has_buffered()) {
      if (!is_readable()) return -1;
      if (size >= buffer_.size()) return receive(ptr, size);  // a large read needs no copy
      const ssize_t received = receive(buffer_.data(), buffer_.size());
      if (received <= 0) return received;
      begin_ = 0;
      end_ = static_cast<std::size_t>(received);
    }
    const std::size_t n = std::min(size, end_ - begin_);
    std::memcpy(ptr, buffer_.data() + begin_, n);
    begin_ += n;
    return static_cast<ssize_t>(n);
  }
  ssize_t write(const char* ptr, size_t size) override {
    if (!is_writable()) return -1;
    ssize_t sent;
    do sent = ::send(fd_, ptr, size, MSG_NOSIGNAL);
    while (sent < 0 && errno == EINTR);
    return sent;
  }
  void get_remote_ip_and_port(std::string& ip, int& port) const override {
    address_of(fd_, true, ip, port);
  }
  void get_local_ip_and_port(std::string& ip, int& port) const override {
    address_of(fd_, false, ip, port);
  }
  socket_t socket() const override { return fd_; }

 private:
  int read_wait_milliseconds() const {
    int wait = 1000 * limits_.read_timeout_seconds;
    if (state_.in_header) {
      const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
          state_.header_deadline - Clock::now());
      wait = std::min<int>(wait, static_cast<int>(std::max<long long>(left.count(), 0)));
    }
    return wait;
  }
  ssize_t receive(char* into, std::size_t size) {
    ssize_t received;
    do received = ::recv(fd_, into, size, 0);
    while (received < 0 && errno == EINTR);
    return received;
  }

  const int fd_;
  const ConnectionLimits& limits_;
  const ConnectionState& state_;
  std::array<char, 4096> buffer_;
  std::size_t begin_ = 0, end_ = 0;
};

}  // namespace

HttpServer::HttpServer(const ConnectionLimits& limits) : limits_(limits) {
  new_task_queue = [limits] {
    return new ConnectionThreads(limits.max_threads, limits.max_active_connections);
  };
  // Small answers go out at once: with Nagle's algorithm and the client's delayed ACK every
  // keep-alive answer waited for the ACK timer.
  set_tcp_nodelay(true);
  set_read_timeout(limits.read_timeout_seconds);
  set_write_timeout(limits.write_timeout_seconds);
  // Idle sockets give their threads back after this. Clients reuse an idle socket for less than
  // the Keep-Alive timeout they are told (undici: 2 s less); the margin must also cover a busy
  // client's delay in reading an answer, so it stays at 5 s.
  set_keep_alive_timeout(limits.idle_seconds);
  set_keep_alive_max_count(10000);  // a slider or a benchmark keeps one connection busy
}

bool HttpServer::set_backlog(int backlog) {
  const int socket = svr_sock_;
  return socket >= 0 && ::listen(socket, backlog) == 0;
}

void HttpServer::header_complete() {
  if (current_connection) current_connection->in_header = false;
}

void HttpServer::close_after_answer() {
  if (current_connection) current_connection->close = true;
}

Clock::time_point HttpServer::request_started() {
  return current_connection ? current_connection->started : Clock::now();
}

bool HttpServer::process_and_close_socket(socket_t sock) {
  ConnectionState state;
  current_connection = &state;
  ConnectionStream stream(sock, limits_, state);
  // Waits for the next request's first byte, up to the idle timeout; an idle connection also
  // ends when the server stops.
  const auto next_request = [&] {
    const auto idle_until = Clock::now() + std::chrono::seconds(limits_.idle_seconds);
    while (!stream.has_buffered()) {
      if (svr_sock_ == INVALID_SOCKET) return false;
      const auto left =
          std::chrono::duration_cast<std::chrono::milliseconds>(idle_until - Clock::now());
      if (left.count() <= 0) return false;
      if (wait_for(sock, POLLIN, static_cast<int>(std::min<long long>(left.count(), 100))) > 0)
        return true;
    }
    return svr_sock_ != INVALID_SOCKET;
  };
  bool ok = false;
  for (std::size_t left = keep_alive_max_count_; left > 0 && next_request(); --left) {
    state.in_header = true;
    state.started = Clock::now();
    state.header_deadline = state.started + std::chrono::seconds(limits_.header_seconds);
    bool connection_closed = false;
    ok = process_request(stream, left == 1, connection_closed, nullptr);
    state.in_header = false;
    if (!ok || connection_closed || state.close) break;
  }
  current_connection = nullptr;
  // A lingering close: the answer is sent and the sending side shut, then what the client still
  // sends (the rest of a refused body) is read and dropped until it closes too, for at most 2 s.
  // Closed with unread bytes, the socket would be reset and the client, still sending, would
  // lose the answer.
  ::shutdown(sock, SHUT_WR);
  const auto linger_until = Clock::now() + std::chrono::seconds(2);
  std::array<char, 16384> sink;
  for (;;) {
    const auto left =
        std::chrono::duration_cast<std::chrono::milliseconds>(linger_until - Clock::now());
    if (left.count() <= 0 || wait_for(sock, POLLIN, static_cast<int>(left.count())) <= 0) break;
    const ssize_t n = ::recv(sock, sink.data(), sink.size(), 0);
    if (n == 0 || (n < 0 && errno != EINTR)) break;
  }
  ::close(sock);
  return ok;
}

void ConnectionThreads::enqueue(std::function<void()> task) {
  std::lock_guard lock(mutex_);
  tasks_.push_back(std::move(task));
  if (idle_ < tasks_.size() && threads_.size() < max_threads_) {
    try {
      threads_.emplace_back([this] { work(); });
      ++idle_;
    } catch (const std::system_error&) {
      // No more threads from the system: the task waits for one of the running threads.
    }
  }
  ready_.notify_one();
}

void ConnectionThreads::shutdown() {
  {
    std::lock_guard lock(mutex_);
    stopping_ = true;
  }
  ready_.notify_all();
  slot_free_.notify_all();
  // httplib enqueues nothing after calling shutdown: threads_ no longer changes.
  for (std::thread& thread : threads_) thread.join();
}

void ConnectionThreads::activate() {
  ConnectionThreads* pool = current_pool;
  if (!pool || holds_slot) return;
  std::unique_lock lock(pool->mutex_);
  pool->slot_free_.wait(lock,
                        [pool] { return pool->active_ < pool->max_active_ || pool->stopping_; });
  ++pool->active_;
  holds_slot = true;
}

void ConnectionThreads::deactivate() {
  ConnectionThreads* pool = current_pool;
  if (!pool || !holds_slot) return;
  {
    std::lock_guard lock(pool->mutex_);
    --pool->active_;
  }
  holds_slot = false;
  pool->slot_free_.notify_one();
}

void ConnectionThreads::work() {
  current_pool = this;
  std::unique_lock lock(mutex_);
  for (;;) {
    ready_.wait(lock, [this] { return stopping_ || !tasks_.empty(); });
    if (tasks_.empty()) return;  // stopping, and every accepted connection was served
    std::function<void()> task = std::move(tasks_.front());
    tasks_.pop_front();
    --idle_;
    lock.unlock();
    task();
    deactivate();
    lock.lock();
    ++idle_;
  }
}

}  // namespace lapmesh::server
