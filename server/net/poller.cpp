#include "server/net/poller.h"

#include <sys/epoll.h>
#include <sys/eventfd.h>
#include <sys/socket.h>
#include <unistd.h>

#include <array>
#include <cerrno>
#include <system_error>

#include <nlohmann/json.hpp>

#include "server/api_error.h"
#include "server/net/connection_threads.h"

namespace lapmesh::server::net {

ConnectionPoller::ConnectionPoller(
    const ConnectionLimits& limits,
    std::function<void(Connection&, ConnectionThreads&, bool reserved)> serve,
    std::function<bool(std::string_view header)> reserved)
    : limits_(limits), serve_(std::move(serve)), reserved_(std::move(reserved)) {
  epoll_ = ::epoll_create1(EPOLL_CLOEXEC);
  wake_fd_ = ::eventfd(0, EFD_CLOEXEC | EFD_NONBLOCK);
  if (epoll_ < 0 || wake_fd_ < 0)
    throw std::system_error(errno, std::generic_category(), "lapmesh serve: epoll");
  epoll_event event{};
  event.events = EPOLLIN;
  event.data.ptr = nullptr;  // the wake-up
  ::epoll_ctl(epoll_, EPOLL_CTL_ADD, wake_fd_, &event);
  thread_ = std::thread([this] { run(); });
}

ConnectionPoller::~ConnectionPoller() {
  {
    std::lock_guard lock(mutex_);
    exiting_ = true;
  }
  wake();
  thread_.join();
  for (const int fd : adopted_) ::close(fd);
  for (auto& [key, connection] : connections_) ::close(connection->fd);
  ::close(wake_fd_);
  ::close(epoll_);
}

void ConnectionPoller::adopt(int fd) {
  {
    std::lock_guard lock(mutex_);
    adopted_.push_back(fd);
  }
  wake();
}

void ConnectionPoller::give_back(Connection& connection) {
  {
    std::lock_guard lock(mutex_);
    returned_.push_back(&connection);
  }
  wake();
}

void ConnectionPoller::attach(ConnectionThreads* pool) {
  std::lock_guard lock(mutex_);
  pool_ = pool;
}

void ConnectionPoller::detach() {
  {
    std::lock_guard lock(mutex_);
    pool_ = nullptr;
    stopping_ = true;
  }
  wake();
}

void ConnectionPoller::wake() {
  const std::uint64_t one = 1;
  [[maybe_unused]] auto ignored = ::write(wake_fd_, &one, sizeof one);
}

void ConnectionPoller::run() {
  std::array<epoll_event, 256> events;
  for (;;) {
    int ready = ::epoll_wait(epoll_, events.data(), static_cast<int>(events.size()), 100);
    if (ready < 0) ready = 0;  // EINTR
    for (int i = 0; i < ready; ++i) {
      if (events[i].data.ptr == nullptr) {
        std::uint64_t count;
        [[maybe_unused]] auto ignored = ::read(wake_fd_, &count, sizeof count);
        continue;
      }
      on_event(*static_cast<Connection*>(events[i].data.ptr), events[i].events);
    }
    std::vector<int> adopted;
    std::vector<Connection*> returned;
    bool stopping, exiting;
    {
      std::lock_guard lock(mutex_);
      adopted.swap(adopted_);
      returned.swap(returned_);
      stopping = stopping_;
      exiting = exiting_;
    }
    for (Connection* connection : returned) after_answer(*connection, stopping);
    for (const int fd : adopted) add(fd, stopping);
    expire(Clock::now(), stopping);
    if (exiting) return;
  }
}

void ConnectionPoller::watch(Connection& c, std::uint32_t events, int operation) {
  epoll_event event{};
  event.events = events;
  event.data.ptr = &c;
  ::epoll_ctl(epoll_, operation, c.fd, &event);
}

void ConnectionPoller::add(int fd, bool stopping) {
  if (stopping) {
    ::close(fd);
    return;
  }
  if (connections_.size() >= limits_.max_connections && !evict_longest_waiting()) {
    ::close(fd);  // every connection held is being answered or sending a request
    return;
  }
  auto owned = std::make_unique<Connection>(fd);
  Connection& c = *owned;
  c.idle_since = Clock::now();
  c.deadline = c.idle_since + std::chrono::seconds(limits_.idle_seconds);
  connections_.emplace(&c, std::move(owned));
  watch(c, EPOLLIN | EPOLLRDHUP, EPOLL_CTL_ADD);
}

bool ConnectionPoller::evict_longest_waiting() {
  Connection* first = nullptr;
  for (auto& [key, c] : connections_)
    if (c->phase == Connection::Phase::waiting &&
        (!first || c->waiting_since() < first->waiting_since()))
      first = c.get();
  if (first) destroy(*first);
  return first != nullptr;
}

void ConnectionPoller::on_event(Connection& c, std::uint32_t events) {
  switch (c.phase) {
    case Connection::Phase::busy:
      if (events & (EPOLLRDHUP | EPOLLHUP | EPOLLERR)) {
        std::lock_guard lock(c.watch_mutex);
        c.client_left = true;
        if (c.watch_flag) c.watch_flag->store(true);
      }
      return;  // one-shot: re-armed when the worker gives it back
    case Connection::Phase::closing: {
      std::array<char, kReadChunk> sink;
      for (;;) {
        const ssize_t n = ::recv(c.fd, sink.data(), sink.size(), MSG_DONTWAIT);
        if (n > 0) continue;
        if (n < 0 && errno == EINTR) continue;
        if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK)) return;
        destroy(c);  // the client closed too, or the socket failed
        return;
      }
    }
    case Connection::Phase::waiting:
      receive_header(c);
      return;
  }
}

void ConnectionPoller::receive_header(Connection& c) {
  bool ended = false;
  for (;;) {
    c.make_room(kReadChunk);
    const ssize_t n = ::recv(c.fd, c.buffer.data() + c.end, c.buffer.size() - c.end, MSG_DONTWAIT);
    if (n > 0) {
      if (c.buffered() == 0) {
        c.started = Clock::now();
        c.deadline = c.started + std::chrono::seconds(limits_.header_seconds);
      }
      c.end += static_cast<std::size_t>(n);
      if (c.header_complete() || c.buffered() > limits_.max_header_bytes) break;
      continue;
    }
    if (n < 0 && errno == EINTR) continue;
    if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK)) break;
    ended = true;  // FIN (n == 0) or an error
    c.peer_closed = true;
    break;
  }
  if (!take_up(c) && ended) destroy(c);
}

bool ConnectionPoller::take_up(Connection& c) {
  switch (header_state(c, limits_)) {
    case HeaderState::too_large:
      answer_and_close(c, api_errors::header_too_large, "Request Header Fields Too Large",
                       "the request header is over the limit of " +
                           std::to_string(limits_.max_header_bytes / 1024) + " KiB");
      return true;
    case HeaderState::malformed: {
      const std::size_t length = c.header_length();
      answer_and_close(c, api_errors::invalid_request, "Bad Request",
                       length > 0
                           ? framing_problem(std::string_view(c.buffer.data() + c.begin, length))
                           : std::string(kBareLineEnd));
      return true;
    }
    case HeaderState::complete:
      dispatch(c);  // also after a FIN: a client may shut its side once its request is sent
      return true;
    case HeaderState::incomplete:
      return false;
  }
  return false;
}

void ConnectionPoller::dispatch(Connection& c) {
  std::lock_guard lock(mutex_);
  if (!pool_) {
    destroy(c);
    return;
  }
  c.phase = Connection::Phase::busy;
  {
    std::lock_guard watch_lock(c.watch_mutex);
    c.client_left = false;
  }
  // After a FIN before the request, only a reset (HUP, ERR) means the client has gone.
  watch(c, (c.peer_closed ? 0u : std::uint32_t{EPOLLRDHUP}) | EPOLLONESHOT);
  if (reserved_(std::string_view(c.buffer.data() + c.begin, c.header_length())))
    pool_->enqueue_probe([this, &c, pool = pool_] { serve_(c, *pool, true); });
  else
    pool_->enqueue_request([this, &c, pool = pool_] { serve_(c, *pool, false); });
}

void ConnectionPoller::after_answer(Connection& c, bool stopping) {
  if (c.close || c.peer_closed || stopping) {
    close_gracefully(c);
    return;
  }
  c.phase = Connection::Phase::waiting;
  c.next_request();
  const auto now = Clock::now();
  c.idle_since = now;
  if (c.buffered() > 0) {  // the start of a pipelined request the worker left (too large?)
    c.started = now;
    c.deadline = now + std::chrono::seconds(limits_.header_seconds);
    if (take_up(c)) return;
  } else {
    c.deadline =
        now + std::chrono::seconds(limits_.keep_alive_seconds + limits_.keep_alive_grace_seconds);
  }
  watch(c, EPOLLIN | EPOLLRDHUP);
}

void ConnectionPoller::close_gracefully(Connection& c) {
  ::shutdown(c.fd, SHUT_WR);
  c.phase = Connection::Phase::closing;
  c.deadline = Clock::now() + std::chrono::seconds(limits_.linger_seconds);
  watch(c, EPOLLIN | EPOLLRDHUP);
}

void ConnectionPoller::answer_and_close(Connection& c, const ErrorCode& error, const char* reason,
                                        const std::string& message) {
  const std::string body =
      nlohmann::json{{"error", {{"code", std::string(error.code)}, {"message", message}}}}.dump();
  const std::string answer =
      "HTTP/1.1 " + std::to_string(error.status) + " " + reason +
      "\r\nContent-Type: application/json\r\nContent-Length: " + std::to_string(body.size()) +
      "\r\nServer-Timing: handler;dur=0\r\nConnection: close\r\n\r\n" + body;
  [[maybe_unused]] auto sent =
      ::send(c.fd, answer.data(), answer.size(), MSG_DONTWAIT | MSG_NOSIGNAL);
  close_gracefully(c);
}

void ConnectionPoller::destroy(Connection& c) {
  ::epoll_ctl(epoll_, EPOLL_CTL_DEL, c.fd, nullptr);
  ::close(c.fd);
  connections_.erase(&c);
}

void ConnectionPoller::expire(Clock::time_point now, bool stopping) {
  std::vector<Connection*> due;
  for (auto& [key, c] : connections_)
    if (c->phase != Connection::Phase::busy &&
        (c->deadline <= now || (stopping && c->phase == Connection::Phase::waiting)))
      due.push_back(c.get());
  for (Connection* c : due) {
    if (c->phase == Connection::Phase::waiting && c->buffered() > 0 && !stopping)
      answer_and_close(*c, api_errors::request_timeout, "Request Timeout",
                       "the request header was not complete within " +
                           std::to_string(limits_.header_seconds) + " s");
    else
      destroy(*c);
  }
}

}  // namespace lapmesh::server::net
