#pragma once
// One client connection as the transport holds it (the poller, the worker answering it, the
// stream httplib reads it through), the limits it is held to, and the one rule for whether the
// request header it has buffered may be framed (RFC 9112). Internal to server/net/.
#include <atomic>
#include <chrono>
#include <cstddef>
#include <cstring>
#include <mutex>
#include <string>
#include <string_view>
#include <vector>

namespace lapmesh::server::net {

using Clock = std::chrono::steady_clock;

// How `lapmesh serve` treats connections (docs/http-api.md, "Reliability").
struct ConnectionLimits {
  std::size_t max_connections =
      4096;  // open connections held (the idle one closest to its timeout yields)
  std::size_t max_threads = 256;      // requests being handled at once, waiting ones included
  std::size_t max_working = 16;       // requests computing their answer at once; more wait
  std::size_t max_large_bodies = 16;  // bodies over 64 KiB read at once (http/framing.cpp)
  // More threads that answer only the probes (HttpServer::reserve_threads_for), so that those
  // are answered while all max_threads are held (requests waiting for a slot or for their body).
  std::size_t reserved_threads = 2;
  int read_timeout_seconds = 3;  // longest wait for the next bytes of a request's body
  // An answer is sent as long as the client takes it at a minimum rate: at least
  // min_send_rate bytes/s over every send_window_seconds it has bytes waiting. Not a fixed time
  // per write: Linux reports a socket writable only once a third of its send buffer (MBs) has
  // drained, which a slow but steady reader takes longer than any short deadline to do.
  std::size_t min_send_rate = 16 * 1024;
  int send_window_seconds = 30;
  int idle_seconds = 5;  // a new connection that sends nothing is closed after this
  // Between requests: clients are told Keep-Alive: timeout=keep_alive_seconds, and the server
  // keeps the connection keep_alive_grace_seconds longer. Clients reuse an idle socket until
  // shortly before the timeout they were told (undici: 1 s), counted from when they read the
  // answer; a client late in reading one (a busy page, a loaded test) would otherwise send its
  // next request into a socket the server is closing. Idle connections cost no thread, and at
  // max_connections the oldest idle one is closed for a new one, so they may stay long.
  int keep_alive_seconds = 15;
  int keep_alive_grace_seconds = 15;
  int header_seconds = 10;  // a request line and headers must be complete within this
  std::size_t max_header_bytes = 64 * 1024;  // a longer request header is a 431
  int linger_seconds = 2;  // after a closing answer, what the client still sends is drained
  int backlog = 1024;      // connections the kernel queues before accept()
};

constexpr std::size_t kReadChunk = 16384;
constexpr std::string_view kHeaderEnd = "\r\n\r\n";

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

// What makes a whole request header (its blank line included) unsafe to frame (RFC 9112), empty
// if nothing: a reader framing it otherwise than this server (a proxy in front) would take part
// of it, or of its body, for another request.
std::string framing_problem(std::string_view header);
// framing_problem's answer for a line that ends in a bare CR or LF.
constexpr std::string_view kBareLineEnd = "the request's lines must end with CRLF";

// The one rule for a request header in the buffer, for the poller and for a worker's next
// pipelined request alike.
enum class HeaderState { incomplete, complete, too_large, malformed };
HeaderState header_state(Connection& c, const ConnectionLimits& limits);

}  // namespace lapmesh::server::net
