// Latency of small answers over one keep-alive connection (what a browser's sliders see).
// usage: node bench/bench_keepalive.mjs URL [N=500] [ROUTE=/api/health] [TOKEN]
//   e.g. node bench/bench_keepalive.mjs http://127.0.0.1:8080 1000
// Prints the median, p90 and max of N sequential requests on one socket, after 20 warm-up ones.
import http from 'node:http';

const [base, countText = '500', route = '/api/health', token] = process.argv.slice(2);
if (!base) {
  console.error('usage: node bench/bench_keepalive.mjs URL [N] [ROUTE] [TOKEN]');
  process.exit(2);
}
const count = Number(countText);
const agent = new http.Agent({ keepAlive: true, maxSockets: 1 });
const headers = token ? { Authorization: `Bearer ${token}` } : {};

function get() {
  return new Promise((resolve, reject) => {
    const start = process.hrtime.bigint();
    const request = http.get(new URL(route, base), { agent, headers }, (response) => {
      response.resume();
      response.on('end', () =>
        resolve({
          ms: Number(process.hrtime.bigint() - start) / 1e6,
          status: response.statusCode,
          reused: request.reusedSocket,
        }),
      );
    });
    request.on('error', reject);
  });
}

for (let i = 0; i < 20; ++i) await get();
const times = [];
let fresh = 0;
for (let i = 0; i < count; ++i) {
  const { ms, status, reused } = await get();
  if (status !== 200) throw new Error(`${route}: status ${status}`);
  if (!reused) ++fresh;
  times.push(ms);
}
agent.destroy();
times.sort((a, b) => a - b);
const at = (q) => times[Math.min(times.length - 1, Math.floor(q * times.length))];
const total = times.reduce((a, b) => a + b, 0);
console.log(
  `${count} keep-alive GET ${route}: median ${at(0.5).toFixed(3)} ms, p90 ${at(0.9).toFixed(3)} ms, ` +
    `max ${times[times.length - 1].toFixed(3)} ms, ${((1000 * count) / total).toFixed(0)} req/s` +
    (fresh ? ` (${fresh} on a new connection)` : ''),
);
