#include "server/http_server.h"

#include <linux/sockios.h>
#include <netdb.h>
#include <poll.h>
#include <sys/epoll.h>
#include <sys/eventfd.h>
#include <sys/ioctl.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cctype>
#include <cerrno>
#include <cstring>
#include <optional>
#include <string>
#include <string_view>
#include <system_error>
#include <unordered_map>

#include <nlohmann/json.hpp>

namespace lapmesh::server {

using Clock = std::chrono::steady_clock;

namespace {

constexpr std::size_t kReadChunk = 16384;
constexpr std::string_view kHeaderEnd = "\r\n\r\n";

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

}  // namespace

// One client connection. The poller owns it and alone creates and destroys it; a worker has it
// between the poller's dispatch and give_back, and the fields marked so are the worker's then.
struct Connection {
  explicit Connection(int socket) : fd(socket) {}

  const int fd;
  // Received, not yet parsed: buffer[begin, end). The poller fills it while a header arrives;
  // the worker's stream reads from it first.
  std::vector<char> buffer = std::vector<char>(kReadChunk);
  std::size_t begin = 0, end = 0;
  Clock::time_point started;  // the first byte of the request arriving now

  // The poller's.
  enum class Phase { waiting, busy, closing } phase = Phase::waiting;
  Clock::time_point deadline;    // waiting: the idle or header deadline; closing: end of the drain
  Clock::time_point idle_since;  // waiting: when it was accepted or its last answer sent
  std::size_t scanned = 0;       // bytes past begin known not to start the header's end
  std::size_t line_ends_checked = 0;  // bytes past begin known to end no line with a bare CR/LF
  bool peer_closed = false;           // the client shut its side before its request was taken up

  // The worker's while busy.
  std::size_t requests = 0;
  bool close = false;  // close after this answer

  // Shared by the poller and a DisconnectWatch of the worker.
  std::mutex watch_mutex;
  std::atomic<bool>* watch_flag = nullptr;
  bool client_left = false;

  std::size_t buffered() const { return end - begin; }
  // Waiting: since when, idle or with its request's first bytes.
  Clock::time_point waiting_since() const { return buffered() > 0 ? started : idle_since; }
  // The length of the request header at the front of the unread bytes, its blank line
  // included; 0 while it is incomplete.
  std::size_t header_length() {
    const std::string_view unread(buffer.data() + begin, buffered());
    const std::size_t from = scanned >= kHeaderEnd.size() ? scanned - kHeaderEnd.size() + 1 : 0;
    const std::size_t at = unread.find(kHeaderEnd, from);
    if (at != std::string_view::npos) return at + kHeaderEnd.size();
    scanned = unread.size();
    return 0;
  }
  bool header_complete() { return header_length() > 0; }
  // Whether a line of the header arriving ends in a bare LF or CR (checked once per byte, however
  // slowly it trickles in).
  bool bare_line_end() {
    const std::string_view unread(buffer.data() + begin, buffered());
    for (std::size_t i = line_ends_checked; i < unread.size(); ++i) {
      if (unread[i] == '\n' && (i == 0 || unread[i - 1] != '\r')) return true;
      if (unread[i] != '\r') continue;
      if (i + 1 == unread.size()) {
        line_ends_checked = i;  // its LF may come next
        return false;
      }
      if (unread[i + 1] != '\n') return true;
    }
    line_ends_checked = unread.size();
    return false;
  }
  // The next bytes start a new request.
  void next_request() { scanned = line_ends_checked = 0; }
  // Room for more bytes at the end, the unread ones moved to the front first.
  void make_room(std::size_t at_least) {
    if (begin > 0) {
      std::memmove(buffer.data(), buffer.data() + begin, buffered());
      end -= begin;
      begin = 0;
    }
    if (buffer.size() - end < at_least) buffer.resize(end + at_least);
  }
};

bool equals_ignoring_case(std::string_view a, std::string_view b) {
  return a.size() == b.size() && std::equal(a.begin(), a.end(), b.begin(), [](char x, char y) {
           return std::tolower(static_cast<unsigned char>(x)) ==
                  std::tolower(static_cast<unsigned char>(y));
         });
}

std::string_view trim_whitespace(std::string_view text) {
  while (!text.empty() && (text.front() == ' ' || text.front() == '\t')) text.remove_prefix(1);
  while (!text.empty() && (text.back() == ' ' || text.back() == '\t')) text.remove_suffix(1);
  return text;
}

namespace {

thread_local Connection* current_connection = nullptr;

// A token character of a field name (RFC 9110, 5.6.2).
bool is_token_char(char c) {
  return std::isalnum(static_cast<unsigned char>(c)) ||
         std::string_view("!#$%&'*+-.^_`|~").find(c) != std::string_view::npos;
}

// What makes a whole request header (its blank line included) unsafe to frame (RFC 9112), empty
// if nothing: a reader framing it otherwise than this server (a proxy in front) would take part
// of it, or of its body, for another request.
constexpr std::string_view kBareLineEnd = "the request's lines must end with CRLF";
std::string framing_problem(std::string_view header) {
  for (std::size_t i = 0; i < header.size(); ++i)
    if ((header[i] == '\n' && (i == 0 || header[i - 1] != '\r')) ||
        (header[i] == '\r' && i + 1 < header.size() && header[i + 1] != '\n'))
      return std::string(kBareLineEnd);
  header.remove_suffix(kHeaderEnd.size() - 2);  // the blank line; the last field's CRLF stays
  const std::size_t line_end = header.find("\r\n");
  const std::string_view request_line = header.substr(0, line_end);
  const std::size_t last_space = request_line.rfind(' ');
  const std::string_view version = last_space == std::string_view::npos
                                       ? std::string_view()
                                       : request_line.substr(last_space + 1);
  std::optional<std::string_view> length;
  std::string coding;  // Transfer-Encoding, every field's value joined
  bool has_coding = false;
  int hosts = 0;
  for (std::size_t at = line_end; at != std::string_view::npos && at + 2 <= header.size();) {
    const std::size_t next = header.find("\r\n", at + 2);
    const std::string_view line = header.substr(at + 2, next - (at + 2));
    at = next;
    if (line.empty()) continue;
    if (line.front() == ' ' || line.front() == '\t')
      return "a header line continues the one before it (obs-fold), which HTTP/1.1 no longer "
             "allows";
    const std::size_t colon = line.find(':');
    if (colon == std::string_view::npos) return "a header line has no colon";
    const std::string_view name = line.substr(0, colon);
    if (name.empty() || !std::all_of(name.begin(), name.end(), is_token_char))
      return "the header name '" + std::string(name.substr(0, 64)) +
             "' is not a token (no whitespace may come before the colon)";
    const std::string_view value = trim_whitespace(line.substr(colon + 1));
    if (std::any_of(value.begin(), value.end(), [](char c) {
          return (static_cast<unsigned char>(c) < 0x20 && c != '\t') || c == 0x7f;
        }))
      return "the value of header " + std::string(name) + " has a control character";
    if (equals_ignoring_case(name, "Content-Length")) {
      if (value.empty() ||
          !std::all_of(value.begin(), value.end(), [](char c) { return c >= '0' && c <= '9'; }))
        return "Content-Length must be a decimal number, got '" + std::string(value.substr(0, 64)) +
               "'";
      if (length && *length != value) return "the request has two different Content-Lengths";
      length = value;
    } else if (equals_ignoring_case(name, "Transfer-Encoding")) {
      coding += (has_coding ? "," : "") + std::string(value);
      has_coding = true;
    } else if (equals_ignoring_case(name, "Host")) {
      ++hosts;
    }
  }
  if (has_coding && length)
    return "a request may not have both Content-Length and Transfer-Encoding";
  if (has_coding && !equals_ignoring_case(trim_whitespace(coding), "chunked"))
    return "Transfer-Encoding must be exactly chunked, got '" + coding.substr(0, 64) + "'";
  if (hosts > 1) return "the request has more than one Host header";
  if (hosts == 0 && version == "HTTP/1.1") return "an HTTP/1.1 request needs a Host header";
  return {};
}

// The one rule for a request header in the buffer, for the poller and for a worker's next
// pipelined request alike.
enum class HeaderState { incomplete, complete, too_large, malformed };
HeaderState header_state(Connection& c, const ConnectionLimits& limits) {
  const std::size_t length = c.header_length();
  if (length > limits.max_header_bytes || (length == 0 && c.buffered() > limits.max_header_bytes))
    return HeaderState::too_large;
  if (length == 0) return c.bare_line_end() ? HeaderState::malformed : HeaderState::incomplete;
  const bool framed = framing_problem(std::string_view(c.buffer.data() + c.begin, length)).empty();
  return framed ? HeaderState::complete : HeaderState::malformed;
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

// The thread that holds every connection no worker is answering (see http_server.h). It alone
// creates, reads while waiting, and destroys connections; workers hand them back through a queue.
// Level-triggered epoll: a waiting connection is watched for input, a busy one (one-shot) for the
// client closing, a closing one for what it still sends.
class ConnectionPoller {
 public:
  ConnectionPoller(const ConnectionLimits& limits, std::function<void(Connection&)> serve)
      : limits_(limits), serve_(std::move(serve)) {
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
  // Closes every connection left; no worker may hold one (the pool has shut down).
  ~ConnectionPoller() {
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

  // From any thread: a new connection.
  void adopt(int fd) {
    {
      std::lock_guard lock(mutex_);
      adopted_.push_back(fd);
    }
    wake();
  }
  // From the worker that answered it.
  void give_back(Connection& connection) {
    {
      std::lock_guard lock(mutex_);
      returned_.push_back(&connection);
    }
    wake();
  }
  // The pool requests are dispatched to, from its creation until it begins to shut down. Once
  // detached, nothing is dispatched: the server is stopping, and connections close.
  void attach(ConnectionThreads* pool) {
    std::lock_guard lock(mutex_);
    pool_ = pool;
  }
  void detach() {
    {
      std::lock_guard lock(mutex_);
      pool_ = nullptr;
      stopping_ = true;
    }
    wake();
  }

 private:
  void wake() {
    const std::uint64_t one = 1;
    [[maybe_unused]] auto ignored = ::write(wake_fd_, &one, sizeof one);
  }

  void run() {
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

  void watch(Connection& c, std::uint32_t events, int operation = EPOLL_CTL_MOD) {
    epoll_event event{};
    event.events = events;
    event.data.ptr = &c;
    ::epoll_ctl(epoll_, operation, c.fd, &event);
  }

  void add(int fd, bool stopping) {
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

  // At the connection limit, the connection that has waited longest makes room: idle (new, or
  // between requests) or with half a header. Idle ones alone yielded before, and a flood of
  // connections that each sent a byte of a request line (reopened before their header deadline)
  // filled the table; a client sends its header at once, so a new client is the last to yield.
  bool evict_longest_waiting() {
    Connection* first = nullptr;
    for (auto& [key, c] : connections_)
      if (c->phase == Connection::Phase::waiting &&
          (!first || c->waiting_since() < first->waiting_since()))
        first = c.get();
    if (first) destroy(*first);
    return first != nullptr;
  }

  void on_event(Connection& c, std::uint32_t events) {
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

  // Reads what a waiting connection has sent; dispatches it once its request header is whole.
  void receive_header(Connection& c) {
    bool ended = false;
    for (;;) {
      c.make_room(kReadChunk);
      const ssize_t n =
          ::recv(c.fd, c.buffer.data() + c.end, c.buffer.size() - c.end, MSG_DONTWAIT);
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

  // What the buffered bytes of a waiting connection call for: a whole header is dispatched, one
  // over the limit (whole or not) is a 431. False while the header is incomplete and in bounds.
  bool take_up(Connection& c) {
    switch (header_state(c, limits_)) {
      case HeaderState::too_large:
        answer_and_close(c, "431 Request Header Fields Too Large", "header_too_large",
                         "the request header is over the limit of " +
                             std::to_string(limits_.max_header_bytes / 1024) + " KiB");
        return true;
      case HeaderState::malformed: {
        const std::size_t length = c.header_length();
        answer_and_close(c, "400 Bad Request", "invalid_request",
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

  void dispatch(Connection& c) {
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
    pool_->enqueue([this, &c] { serve_(c); });
  }

  void after_answer(Connection& c, bool stopping) {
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

  // A lingering close: the sending side is shut, then what the client still sends (the rest of a
  // refused body) is read and dropped until it closes too, for at most the linger time. Closed
  // with unread bytes, the socket would be reset and a client still sending would lose the answer.
  void close_gracefully(Connection& c) {
    ::shutdown(c.fd, SHUT_WR);
    c.phase = Connection::Phase::closing;
    c.deadline = Clock::now() + std::chrono::seconds(limits_.linger_seconds);
    watch(c, EPOLLIN | EPOLLRDHUP);
  }

  // For a request refused before any worker saw it: the answer is small and sent without waiting
  // (what the socket does not take at once is dropped), then the connection closes.
  void answer_and_close(Connection& c, const std::string& status, const std::string& code,
                        const std::string& message) {
    const std::string body =
        nlohmann::json{{"error", {{"code", code}, {"message", message}}}}.dump();
    const std::string answer =
        "HTTP/1.1 " + status +
        "\r\nContent-Type: application/json\r\nContent-Length: " + std::to_string(body.size()) +
        "\r\nServer-Timing: handler;dur=0\r\nConnection: close\r\n\r\n" + body;
    [[maybe_unused]] auto sent =
        ::send(c.fd, answer.data(), answer.size(), MSG_DONTWAIT | MSG_NOSIGNAL);
    close_gracefully(c);
  }

  void destroy(Connection& c) {
    ::epoll_ctl(epoll_, EPOLL_CTL_DEL, c.fd, nullptr);
    ::close(c.fd);
    connections_.erase(&c);
  }

  // Deadlines, checked on every turn: an idle connection closes, a header still incomplete is a
  // 408, a lingering close ends. Once stopping, idle connections close at once.
  void expire(Clock::time_point now, bool stopping) {
    std::vector<Connection*> due;
    for (auto& [key, c] : connections_)
      if (c->phase != Connection::Phase::busy &&
          (c->deadline <= now || (stopping && c->phase == Connection::Phase::waiting)))
        due.push_back(c.get());
    for (Connection* c : due) {
      if (c->phase == Connection::Phase::waiting && c->buffered() > 0 && !stopping)
        answer_and_close(*c, "408 Request Timeout", "request_timeout",
                         "the request header was not complete within " +
                             std::to_string(limits_.header_seconds) + " s");
      else
        destroy(*c);
    }
  }

  const ConnectionLimits limits_;
  const std::function<void(Connection&)> serve_;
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

HttpServer::HttpServer(const ConnectionLimits& limits)
    : limits_(limits),
      poller_(std::make_unique<ConnectionPoller>(
          limits_, [this](Connection& connection) { serve(connection); })) {
  new_task_queue = [this] {
    auto* pool = new ConnectionThreads(limits_.max_threads, limits_.max_working,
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

void HttpServer::close_after_answer() {
  if (current_connection) current_connection->close = true;
}

Clock::time_point HttpServer::request_started() {
  return current_connection ? current_connection->started : Clock::now();
}

DisconnectWatch::DisconnectWatch(std::atomic<bool>* flag) : connection_(current_connection) {
  if (!connection_) return;
  std::lock_guard lock(connection_->watch_mutex);
  connection_->watch_flag = flag;
  if (connection_->client_left) flag->store(true);
}

DisconnectWatch::~DisconnectWatch() {
  if (!connection_) return;
  std::lock_guard lock(connection_->watch_mutex);
  connection_->watch_flag = nullptr;
}

bool DisconnectWatch::client_left() const {
  if (!connection_) return false;
  std::lock_guard lock(connection_->watch_mutex);
  return connection_->client_left;
}

// httplib's accept loop hands each new socket here, on a pool thread: the poller takes it.
bool HttpServer::process_and_close_socket(socket_t sock) {
  poller_->adopt(sock);
  return true;
}

void HttpServer::serve(Connection& connection) {
  current_connection = &connection;
  ConnectionStream stream(connection, limits_);
  for (;;) {
    const bool last = ++connection.requests >= keep_alive_max_count_ || svr_sock_ == INVALID_SOCKET;
    bool connection_closed = false;
    const bool ok = process_request(stream, last, connection_closed, nullptr);
    ConnectionThreads::release_all();
    if (!ok || connection_closed || last) connection.close = true;
    if (connection.close) break;
    connection.next_request();
    // Not whole, too large or malformed: the poller waits for the rest, or answers 431 or 400.
    if (header_state(connection, limits_) != HeaderState::complete) break;
    connection.started = Clock::now();  // pipelined: answered at once
  }
  current_connection = nullptr;
  poller_->give_back(connection);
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
  if (before_shutdown_) before_shutdown_();  // nothing more is dispatched to this pool
  {
    std::lock_guard lock(mutex_);
    stopping_ = true;
  }
  ready_.notify_all();
  slot_free_.notify_all();
  // httplib enqueues nothing after calling shutdown, nor the poller once detached: threads_ no
  // longer changes.
  for (std::thread& thread : threads_) thread.join();
}

namespace {
// The pool this thread works for (null outside one), and the slots its request holds.
thread_local ConnectionThreads* current_pool = nullptr;
thread_local bool holds_slot[2] = {false, false};
}  // namespace

bool ConnectionThreads::acquire(Slot slot, Clock::duration patience) {
  ConnectionThreads* pool = current_pool;
  const auto kind = static_cast<std::size_t>(slot);
  if (!pool || holds_slot[kind]) return true;
  std::unique_lock lock(pool->mutex_);
  const auto free = [pool, kind] {
    return pool->active_[kind] < pool->max_[kind] || pool->stopping_;
  };
  if (patience == Clock::duration::max())
    pool->slot_free_.wait(lock, free);
  else if (!pool->slot_free_.wait_for(lock, patience, free))
    return false;
  ++pool->active_[kind];
  holds_slot[kind] = true;
  return true;
}

void ConnectionThreads::release(Slot slot) {
  ConnectionThreads* pool = current_pool;
  const auto kind = static_cast<std::size_t>(slot);
  if (!pool || !holds_slot[kind]) return;
  {
    std::lock_guard lock(pool->mutex_);
    --pool->active_[kind];
  }
  holds_slot[kind] = false;
  pool->slot_free_.notify_all();  // waiters of both kinds share the condition
}

bool ConnectionThreads::holds(Slot slot) { return holds_slot[static_cast<std::size_t>(slot)]; }

WorkSlotYield::WorkSlotYield() : yielded_(ConnectionThreads::holds(ConnectionThreads::Slot::work)) {
  if (yielded_) ConnectionThreads::release(ConnectionThreads::Slot::work);
}

WorkSlotYield::~WorkSlotYield() {
  if (yielded_) ConnectionThreads::acquire(ConnectionThreads::Slot::work);
}

void ConnectionThreads::release_all() {
  release(Slot::large_body);
  release(Slot::work);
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
    task();  // serve() gives back the slots after each request
    lock.lock();
    ++idle_;
  }
}

}  // namespace lapmesh::server
