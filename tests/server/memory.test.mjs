// Memory (issue 11, item 8): /metrics reports the process's RSS against the cache budget and the
// jobs' reserved working memory; a spectrum job that alone needs more than --job-memory-mb is
// refused when posted, and jobs that do not fit together wait for each other.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import fs from 'node:fs';
import net from 'node:net';
import {
  startServer,
  client,
  json,
  expectError,
  upload,
  waitForJob,
  sanitized,
  meshBytes,
} from './harness.mjs';

const gauge = (text, name) => {
  const line = text.split('\n').find((l) => l.startsWith(`${name} `));
  assert.ok(line, `${name} is not in /metrics`);
  return Number(line.split(' ')[1]);
};

test('/metrics reports resident memory, the cache budget and use, and job memory', async () => {
  const server = await startServer({ args: ['--cache-mb', '48', '--job-memory-mb', '300'] });
  try {
    const api = client(server);
    await upload(api, 'hand_lowres.obj');
    const text = await (await api('/metrics')).text();
    const rss = gauge(text, 'lapmesh_process_resident_bytes');
    assert.ok(rss > 2 ** 20 && rss < 2 ** 36, `RSS ${rss}`);
    assert.equal(gauge(text, 'lapmesh_cache_budget_bytes'), 48 << 20);
    assert.ok(gauge(text, 'lapmesh_cache_bytes') > 0);
    assert.equal(gauge(text, 'lapmesh_job_memory_reserved_bytes'), 0);
    assert.equal(gauge(text, 'lapmesh_job_memory_limit_bytes'), 300 << 20);
  } finally {
    await server.stop();
  }
});

test('a spectrum job over --job-memory-mb is refused at POST; jobs that do not fit together wait', async () => {
  const server = await startServer({ args: ['--job-memory-mb', '16', '--workers', '2'] });
  try {
    const api = client(server);
    const mesh = await upload(api, 'fandisk.obj'); // 6,475 vertices: the block method
    const post = (body) =>
      api(`/api/meshes/${mesh.id}/spectra`, { method: 'POST', body: JSON.stringify(body) });
    const error = await expectError(
      await post({ laplacian: 'cotan', k: 100 }),
      422,
      'invalid_parameter',
    );
    assert.match(
      error.message,
      /k = 100 on 6475 vertices needs about \d+ MB of working memory; a job may have 16 MB \(--job-memory-mb\): ask for at most k = \d+/,
    );
    const fits = Number(error.message.match(/at most k = (\d+)/)[1]);
    assert.ok(fits >= 10 && fits < 100, error.message);
    // Each of these fits alone, two do not: the second waits for the first (workers: 2).
    const k = fits;
    const jobs = [
      (await json(await post({ laplacian: 'cotan', k }), 202)).job,
      (await json(await post({ laplacian: 'graph', k }), 202)).job,
    ];
    const limit = 16 << 20;
    let seen = 0;
    const watching = (async () => {
      for (let i = 0; i < 2000; ++i) {
        const reserved = gauge(
          await (await api('/metrics')).text(),
          'lapmesh_job_memory_reserved_bytes',
        );
        assert.ok(reserved <= limit, `${reserved} bytes reserved, over the limit`);
        seen = Math.max(seen, reserved);
        const states = await Promise.all(
          jobs.map(async (job) => (await json(await api(job.url), 200)).state),
        );
        if (states.every((s) => !['queued', 'running'].includes(s))) return;
        await new Promise((r) => setTimeout(r, 20));
      }
    })();
    for (const job of jobs) assert.equal((await waitForJob(api, job.url)).state, 'done');
    await watching;
    assert.ok(seen > 0, 'the running jobs reserved nothing');
    assert.equal(
      gauge(await (await api('/metrics')).text(), 'lapmesh_job_memory_reserved_bytes'),
      0,
    );
    assert.equal((await json(await api(`/api/meshes/${mesh.id}/spectra/graph`), 200)).k, k);
  } finally {
    await server.stop();
  }
});

// The reservation against the job's measured peak, as bench/job_memory.sh measures it: the
// server's peak resident memory during the job (VmHWM, reset through clear_refs just before it)
// over its resident memory before it, the mesh uploaded. spot (11,533 vertices), k = 50, in both
// precisions: the estimate was 15 % under a float32 job's peak when it counted its partial copies
// at half (docs/http-api.md#memory). The bounds leave room for the peaks' spread between runs
// (when the partial spectrum is published): −10 % to +35 %.
test("a spectrum job's reservation is near its measured peak in both precisions", async (t) => {
  // A server each: the memory a first job freed would be reused by the second unmeasured.
  for (const basis_precision of ['float64', 'float32']) {
    const server = await startServer();
    t.after(() => server.stop());
    if (sanitized(server)) {
      t.skip("the sanitizers' shadow memory and quarantine change what a job holds");
      return;
    }
    const pid = server.child.pid;
    const kib = (key) =>
      Number(
        fs.readFileSync(`/proc/${pid}/status`, 'utf8').match(new RegExp(`${key}:\\s+(\\d+)`))[1],
      );
    const api = client(server);
    const mesh = await upload(api, 'spot.obj');
    await new Promise((r) => setTimeout(r, 2000)); // the server trims freed memory once a second
    const before = kib('VmRSS');
    try {
      fs.writeFileSync(`/proc/${pid}/clear_refs`, '5'); // VmHWM := VmRSS
    } catch {
      t.skip('cannot reset the peak resident memory (/proc/PID/clear_refs)');
      return;
    }
    const { job } = await json(
      await api(`/api/meshes/${mesh.id}/spectra`, {
        method: 'POST',
        body: JSON.stringify({ laplacian: 'cotan', k: 50, basis_precision }),
      }),
      202,
    );
    let reserved = 0;
    for (let i = 0; i < 3000; ++i) {
      const metrics = await (await api('/metrics')).text();
      reserved = Math.max(reserved, gauge(metrics, 'lapmesh_job_memory_reserved_bytes'));
      const { state } = await json(await api(job.url), 200);
      if (!['queued', 'running'].includes(state)) break;
      await new Promise((r) => setTimeout(r, 20));
    }
    assert.equal((await waitForJob(api, job.url)).state, 'done');
    const peak = (kib('VmHWM') - before) * 1024;
    const ratio = reserved / peak;
    assert.ok(
      ratio >= 0.9 && ratio <= 1.35,
      `${basis_precision}: reserved ${reserved} bytes, peak ${peak} (${ratio.toFixed(3)})`,
    );
  }
});

test('RSS comes back near the cache budget after many edit sessions from many clients', async (t) => {
  // With a thread per connection, glibc's per-thread arenas and the freed middles of their heaps
  // kept the memory of evicted factorisations resident (770 MB with a 64 MB budget).
  const server = await startServer({ args: ['--cache-mb', '16'] });
  try {
    const api = client(server);
    const mesh = await upload(api, 'spot.obj');
    if (sanitized(server)) {
      t.skip('a sanitizer build has its own allocator');
      return;
    }
    const rss = async () =>
      1024 *
      Number(
        fs.readFileSync(`/proc/${server.child.pid}/status`, 'utf8').match(/VmRSS:\s+(\d+)/)[1],
      );
    const before = await rss();
    const diagonal = Math.hypot(...mesh.bbox.max.map((x, i) => x - mesh.bbox.min[i]));
    let next = 0;
    await Promise.all(
      Array.from({ length: 8 }, async () => {
        while (next < 40) {
          const s = next++;
          const center = (s * 7919) % mesh.vertices;
          const roi = { center, radius: diagonal * (0.3 + 0.04 * (s % 5)) };
          for (let frame = 1; frame <= 3; ++frame) {
            const response = await api(`/api/meshes/${mesh.id}/edit`, {
              method: 'POST',
              headers: { Accept: 'application/octet-stream' },
              body: JSON.stringify({
                method: 'arap',
                roi,
                iterations: 5,
                drag: `s${s}`,
                handles: [{ vertex: center, position: [0, 0.001 * frame, 0] }],
              }),
            });
            if (response.status !== 200)
              assert.fail(`edit: ${response.status} ${await response.text()}`);
            await response.arrayBuffer();
          }
        }
      }),
    );
    await new Promise((r) => setTimeout(r, 2500)); // the trimmer runs once a second
    const after = await rss();
    const grown = (after - before) / 2 ** 20;
    assert.ok(grown < 16 + 24, `RSS grew by ${grown.toFixed(0)} MB with a 16 MB cache budget`);
  } finally {
    await server.stop();
  }
});

test('an upload whose parse cannot fit in --job-memory-mb is a 413 naming it, before its parse', async () => {
  // nefertiti: 3.6 MB of OBJ declaring 100k faces, about 29 MB to parse at 256 bytes a face.
  const server = await startServer({ args: ['--job-memory-mb', '16'] });
  try {
    const api = client(server);
    const error = await expectError(
      await api('/api/meshes?name=nefertiti.obj', {
        method: 'POST',
        body: meshBytes('nefertiti.obj'),
      }),
      413,
      'too_large',
    );
    assert.match(
      error.message,
      /parsing this upload needs about \d+ MB of working memory; this server has 16 MB for jobs and uploads together \(--job-memory-mb\)/,
    );
    assert.equal((await json(await api('/api/meshes'), 200)).meshes.length, 0);
    // A small one fits.
    await upload(api, 'hand_lowres.obj');
    assert.equal(
      gauge(await (await api('/metrics')).text(), 'lapmesh_upload_memory_reserved_bytes'),
      0,
    );
  } finally {
    await server.stop();
  }
});

// A server whose --job-memory-mb a running spectrum job (nefertiti, k = 500) fills but for half a
// MB. The job's reservation is read from a first server, started once for the tests below.
const jobFillingTheBudget = (() => {
  const job = { laplacian: 'cotan', k: 500 };
  const reservation = async (server) => {
    const api = client(server);
    const mesh = await upload(api, 'nefertiti.obj');
    const posted = await json(
      await api(`/api/meshes/${mesh.id}/spectra`, { method: 'POST', body: JSON.stringify(job) }),
      202,
    );
    for (let i = 0; i < 600; ++i) {
      const reserved = gauge(
        await (await api('/metrics')).text(),
        'lapmesh_job_memory_reserved_bytes',
      );
      if (reserved > 0) return { api, url: posted.job.url, reserved };
      await new Promise((r) => setTimeout(r, 50));
    }
    assert.fail('the job reserved no memory');
  };
  let reserved;
  return async (t) => {
    if (reserved === undefined) {
      const server = await startServer({ args: ['--max-k', '500'] });
      try {
        const first = await reservation(server);
        reserved = first.reserved;
        await first.api(first.url, { method: 'DELETE' });
      } finally {
        await server.stop();
      }
    }
    const limitMb = Math.ceil(reserved / 2 ** 20 + 0.5);
    const server = await startServer({
      args: ['--max-k', '500', '--job-memory-mb', `${limitMb}`],
    });
    t.after(() => server.stop());
    return reservation(server);
  };
})();

test('a small upload parses at once beside a running job that holds all of --job-memory-mb', async (t) => {
  // fandisk (380 KB, 13k faces: about 3.7 MB to parse) is within the small uploads' allowance.
  const { api, url } = await jobFillingTheBudget(t);
  const start = Date.now();
  const response = await api('/api/meshes?name=fandisk.obj', {
    method: 'POST',
    body: meshBytes('fandisk.obj'),
  });
  const seconds = (Date.now() - start) / 1000;
  const state = (await json(await api(url), 200)).state;
  await json(response, 201);
  assert.ok(seconds < 5, `stored after ${seconds} s`);
  if (state !== 'running') t.diagnostic(`the job ended (${state}) before the upload was answered`);
  const text = await (await api('/metrics')).text();
  assert.equal(gauge(text, 'lapmesh_small_upload_memory_reserved_bytes'), 0);
  assert.equal(gauge(text, 'lapmesh_small_upload_memory_limit_bytes'), 64 << 20);
  await api(url, { method: 'DELETE' });
});

test('a large upload waits for the working memory a running job holds: 503 busy with Retry-After, or after the job', async (t) => {
  // nefertiti again with a comment added (other bytes, so not the stored mesh): 3.6 MB and 100k
  // faces, about 29 MB to parse, over the small uploads' 16 MB and more than the job leaves.
  const { api, url } = await jobFillingTheBudget(t);
  const start = Date.now();
  const response = await api('/api/meshes?name=nefertiti.obj', {
    method: 'POST',
    body: Buffer.concat([meshBytes('nefertiti.obj'), Buffer.from('\n# another copy\n')]),
  });
  const seconds = (Date.now() - start) / 1000;
  const state = (await json(await api(url), 200)).state;
  if (response.status === 503) {
    const error = await expectError(response, 503, 'busy');
    assert.match(error.message, /memory to parse this upload \(about \d+ MB\) did not come free/);
    assert.equal(response.headers.get('retry-after'), '5');
    assert.ok(seconds > 9 && seconds < 30, `refused after ${seconds} s`);
    assert.equal(state, 'running', 'refused although the job had ended');
  } else {
    // A machine fast enough to finish the job within the wait: the upload parsed after it.
    await json(response, 201);
    assert.notEqual(state, 'running', `stored in ${seconds} s beside the running job`);
  }
  await api(url, { method: 'DELETE' });
  assert.equal(
    gauge(await (await api('/metrics')).text(), 'lapmesh_upload_memory_reserved_bytes'),
    0,
  );
});

test('large bodies being received reserve their size: one that does not fit beside the others is a 503', async (t) => {
  // --max-upload-mb 40: bodies hold at most 80 MB together. Two 30 MB uploads trickle in (above
  // the minimum rate); a third does not fit beside them and is refused unread.
  const server = await startServer({ args: ['--max-upload-mb', '40'] });
  const api = client(server);
  const { hostname, port } = new URL(server.url);
  const announced = 30_000_000;
  const head = `POST /api/meshes?name=big.obj HTTP/1.1\r\nHost: x\r\nContent-Length: ${announced}\r\n\r\n`;
  const sockets = [];
  // The trickling uploads end before the server stops (it waits for requests in flight).
  t.after(async () => {
    sockets.forEach((s) => s.destroy());
    await server.stop();
  });
  const trickle = () => {
    const socket = net.connect({ host: hostname, port: Number(port) }, () => socket.write(head));
    socket.on('error', () => {});
    const timer = setInterval(() => socket.write(Buffer.alloc(32 * 1024, 0x20)), 500);
    socket.on('close', () => clearInterval(timer));
    t.after(() => clearInterval(timer));
    sockets.push(socket);
  };
  trickle();
  trickle();
  let text;
  for (let i = 0; i < 100; ++i) {
    text = await (await api('/metrics')).text();
    if (gauge(text, 'lapmesh_body_memory_reserved_bytes') >= 2 * announced) break;
    await new Promise((r) => setTimeout(r, 50));
  }
  assert.equal(gauge(text, 'lapmesh_body_memory_reserved_bytes'), 2 * announced);
  assert.equal(gauge(text, 'lapmesh_body_memory_limit_bytes'), 80 << 20);
  const start = Date.now();
  const answer = await new Promise((resolve, reject) => {
    const socket = net.connect({ host: hostname, port: Number(port) }, () => socket.write(head));
    sockets.push(socket);
    let received = '';
    socket.on('data', (chunk) => {
      received += chunk;
      if (received.includes('\r\n\r\n') && received.includes('}')) resolve(received);
    });
    socket.on('error', reject);
    socket.on('close', () => resolve(received));
  });
  const seconds = (Date.now() - start) / 1000;
  assert.match(answer, /^HTTP\/1\.1 503/);
  assert.match(answer, /Retry-After: 5/i);
  assert.match(answer, /the memory of a large request body came free in time/);
  assert.ok(seconds > 9 && seconds < 20, `refused after ${seconds} s`);
  // A small upload is still stored meanwhile.
  await upload(api, 'hand_lowres.obj');
});
