// The container test (issue 13), against a real Docker engine; scripts/test.sh runs it when
// Docker can run. It builds the image from a clean checkout of HEAD (git archive), runs it with a
// volume and a token on a loopback port, uploads a mesh, computes a spectrum, filters it,
// restarts the container and finds both, waits for `healthy`, checks that the server is not root
// and that `docker stop` during a job exits 0 within the deadline; then it runs the compose
// replicas profile (two replicas on one volume behind nginx) and drives it through the proxy.
//   node tests/docker/container_test.mjs
// Environment: DOCKER (the client; default /usr/bin/docker when present), DOCKER_COMPOSE
// (default docker-compose), LAPMESH_CA_CERTS (an extra CA bundle for npm in the build stage;
// default /etc/ssl/certs/ca-certificates.crt when it exists; "" for none).
import assert from 'node:assert/strict';
import { execFileSync, spawnSync } from 'node:child_process';
import fs from 'node:fs';
import net from 'node:net';
import os from 'node:os';
import path from 'node:path';
import { fileURLToPath } from 'node:url';

const repo = path.resolve(path.dirname(fileURLToPath(import.meta.url)), '../..');
const docker =
  process.env.DOCKER ?? (fs.existsSync('/usr/bin/docker') ? '/usr/bin/docker' : 'docker');
const compose = (process.env.DOCKER_COMPOSE ?? 'docker-compose').split(' ');
const defaultCa = '/etc/ssl/certs/ca-certificates.crt';
const caCerts = process.env.LAPMESH_CA_CERTS ?? (fs.existsSync(defaultCa) ? defaultCa : '');
const run = `${process.pid}`;
const image = `lapmesh:test`;
const proxyImage = `lapmesh-proxy:test`;
const container = `lapmesh-test-${run}`;
const volume = `lapmesh-test-data-${run}`;
const project = `lapmesh-test-${run}`;
const token = `container-test-token-${run}`;
const work = fs.mkdtempSync(path.join(os.tmpdir(), 'lapmesh-container-test-'));
const started = Date.now();
const sleep = (ms) => new Promise((r) => setTimeout(r, ms));

function sh(command, args, { input, env, allowFailure = false, quiet = false } = {}) {
  const result = spawnSync(command, args, {
    input,
    env: { ...process.env, ...env },
    encoding: 'utf8',
    maxBuffer: 1 << 28,
    stdio: [input === undefined ? 'ignore' : 'pipe', 'pipe', quiet ? 'pipe' : 'inherit'],
  });
  if (result.status !== 0 && !allowFailure)
    throw new Error(`${command} ${args.join(' ')} exited ${result.status}: ${result.stderr ?? ''}`);
  return result;
}
const dockerOut = (...args) => sh(docker, args, { quiet: true }).stdout.trim();

async function step(name, body) {
  const start = Date.now();
  await body();
  console.log(`ok - ${name} (${((Date.now() - start) / 1000).toFixed(1)} s)`);
}

const freePort = () =>
  new Promise((resolve) => {
    const server = net.createServer().listen(0, '127.0.0.1', () => {
      const { port } = server.address();
      server.close(() => resolve(port));
    });
  });

function api(base) {
  return (route, init = {}) =>
    fetch(base + route, {
      ...init,
      headers: { Authorization: `Bearer ${token}`, Connection: 'close', ...(init.headers ?? {}) },
    });
}
async function expectStatus(response, status) {
  const text = await response.text();
  assert.equal(response.status, status, `expected ${status}: ${text}`);
  return text ? JSON.parse(text) : null;
}
const post = (body) => ({
  method: 'POST',
  body: JSON.stringify(body),
  headers: { 'Content-Type': 'application/json' },
});

async function waitFor(what, timeoutMs, probe) {
  const end = Date.now() + timeoutMs;
  for (;;) {
    try {
      const value = await probe();
      if (value) return value;
    } catch {
      /* not yet */
    }
    if (Date.now() > end) throw new Error(`timed out after ${timeoutMs} ms waiting for ${what}`);
    await sleep(250);
  }
}
const serving = (call) =>
  waitFor('the server', 60000, async () => (await call('/api/health')).status === 200);

async function finishedJob(call, job) {
  return waitFor(`job ${job.id}`, 300000, async () => {
    const now = await expectStatus(await call(job.url), 200);
    if (['queued', 'running'].includes(now.state)) return null;
    assert.equal(now.state, 'done', now.message);
    return now;
  });
}

const mesh = fs.readFileSync(path.join(repo, 'tests/data/meshes/spot_low_resolution.obj'));
const bigMesh = fs.readFileSync(path.join(repo, 'tests/data/meshes/nefertiti.obj'));

function cleanup() {
  sh(docker, ['rm', '-f', container], { allowFailure: true, quiet: true });
  sh(docker, ['volume', 'rm', '-f', volume], { allowFailure: true, quiet: true });
  if (fs.existsSync(path.join(work, 'src', 'docker', 'compose.yaml')))
    sh(
      compose[0],
      [
        ...compose.slice(1),
        '-p',
        project,
        '-f',
        path.join(work, 'src/docker/compose.yaml'),
        '--profile',
        'replicas',
        'down',
        '-v',
        '--remove-orphans',
      ],
      { allowFailure: true, quiet: true, env: composeEnv },
    );
  fs.rmSync(work, { recursive: true, force: true });
}
let composeEnv = {};
// A signal or an emptied event loop must not end the test silently or leave containers behind.
for (const signal of ['SIGINT', 'SIGTERM', 'SIGHUP'])
  process.on(signal, () => {
    console.error(`container test: ${signal}`);
    cleanup();
    process.exit(1);
  });
process.on('exit', (code) => {
  if (code !== 0) console.error(`container test: exit ${code}`);
});

try {
  const src = path.join(work, 'src');
  await step('clean checkout of HEAD (git archive)', async () => {
    fs.mkdirSync(src);
    const archive = execFileSync('git', ['-C', repo, 'archive', '--format=tar', 'HEAD'], {
      maxBuffer: 1 << 30,
    });
    sh('tar', ['-x', '-C', src], { input: archive });
  });

  await step('base image (pulled, or made with debootstrap)', async () => {
    sh(path.join(src, 'docker/make-base-image.sh'), [], { env: { DOCKER: docker } });
  });

  let buildSeconds = 0;
  await step('docker build (docker/Dockerfile)', async () => {
    const start = Date.now();
    const secret = caCerts ? ['--secret', `id=ca_certs,src=${caCerts}`] : [];
    sh(
      docker,
      ['build', '-q', '-f', path.join(src, 'docker/Dockerfile'), '-t', image, ...secret, src],
      { env: { DOCKER_BUILDKIT: '1' } },
    );
    sh(
      docker,
      ['build', '-q', '-f', path.join(src, 'docker/nginx.Dockerfile'), '-t', proxyImage, src],
      { env: { DOCKER_BUILDKIT: '1' } },
    );
    buildSeconds = (Date.now() - start) / 1000;
  });

  await step('the runtime image: size, no toolchain, no CA secret', async () => {
    const bytes = Number(dockerOut('image', 'inspect', '-f', '{{.Size}}', image));
    console.log(
      `# runtime image ${image}: ${(bytes / 1e6).toFixed(0)} MB (build ${buildSeconds.toFixed(0)} s)`,
    );
    assert.ok(bytes <= 300e6, `the runtime image is ${bytes} bytes, over the 300 MB target`);
    const inside = sh(
      docker,
      [
        'run',
        '--rm',
        '--entrypoint',
        'bash',
        image,
        '-c',
        'for t in g++ cmake npm node; do command -v $t; done; ls /run/secrets 2>/dev/null; ' +
          'test -f /opt/lapmesh/web/index.html && echo web-ok; lapmesh --help | head -n1',
      ],
      { quiet: true },
    ).stdout;
    assert.match(inside, /web-ok/);
    assert.match(inside, /usage: lapmesh/);
    assert.doesNotMatch(inside, /g\+\+|cmake|npm|node\b|ca_certs/);
    // Every package the page depends on is in the image.
    const { dependencies = {} } = JSON.parse(
      fs.readFileSync(path.join(src, 'package.json'), 'utf8'),
    );
    for (const name of Object.keys(dependencies))
      sh(docker, [
        'run',
        '--rm',
        '--entrypoint',
        'test',
        image,
        '-f',
        `/opt/lapmesh/node_modules/${name}/package.json`,
      ]);
  });

  const port = await freePort();
  const call = api(`http://127.0.0.1:${port}`);
  let id;
  let eigenvalues;
  let filtered;
  await step('docker run with a volume and a token; upload, spectrum, filter', async () => {
    sh(
      docker,
      [
        'run',
        '-d',
        '--name',
        container,
        '-p',
        `127.0.0.1:${port}:8080`,
        '-v',
        `${volume}:/data`,
        '-e',
        `LAPMESH_TOKEN=${token}`,
        '-e',
        'LAPMESH_CACHE_MB=256',
        image,
      ],
      { quiet: true },
    );
    await serving(call);
    assert.equal(
      (await fetch(`http://127.0.0.1:${port}/api/meshes`, { headers: { Connection: 'close' } }))
        .status,
      401,
    );
    ({ id } = await expectStatus(
      await call('/api/meshes?name=spot_low_resolution.obj', { method: 'POST', body: mesh }),
      201,
    ));
    const { job } = await expectStatus(
      await call(`/api/meshes/${id}/spectra`, post({ laplacian: 'cotan', k: 30 })),
      202,
    );
    await finishedJob(call, job);
    ({ eigenvalues } = await expectStatus(await call(`/api/meshes/${id}/spectra/cotan`), 200));
    assert.equal(eigenvalues.length, 30);
    const response = await call(`/api/meshes/${id}/filter`, {
      ...post({ type: 'lowpass', k: 10 }),
      headers: { Accept: 'application/octet-stream' },
    });
    assert.equal(response.status, 200);
    filtered = Buffer.from(await response.arrayBuffer());
    assert.equal(filtered.length, 829 * 12);
    assert.equal(
      (await fetch(`http://127.0.0.1:${port}/`, { headers: { Connection: 'close' } })).status,
      200,
    );
  });

  await step('health becomes healthy; the server is not root', async () => {
    await waitFor(
      'healthy',
      90000,
      async () => dockerOut('inspect', '-f', '{{.State.Health.Status}}', container) === 'healthy',
    );
    const uid = dockerOut('exec', container, 'sh', '-c', "awk '/^Uid:/ {print $2}' /proc/1/status");
    assert.notEqual(uid, '0');
    assert.equal(dockerOut('exec', container, 'id', '-un'), 'lapmesh');
  });

  await step(
    'docker stop during a job: exit 0 within the deadline; restart finds mesh and spectrum',
    async () => {
      const { id: bigId } = await expectStatus(
        await call('/api/meshes?name=nefertiti.obj', { method: 'POST', body: bigMesh }),
        201,
      );
      const { job } = await expectStatus(
        await call(`/api/meshes/${bigId}/spectra`, post({ laplacian: 'cotan', k: 400 })),
        202,
      );
      await waitFor(
        'the job to run',
        60000,
        async () => (await expectStatus(await call(job.url), 200)).state === 'running',
      );
      const start = Date.now();
      sh(docker, ['stop', container], { quiet: true });
      const seconds = (Date.now() - start) / 1000;
      assert.equal(
        dockerOut('inspect', '-f', '{{.State.ExitCode}}', container),
        '0',
        dockerOut('logs', container),
      );
      assert.ok(seconds < 8, `docker stop took ${seconds} s`);
      console.log(`# docker stop during a job: ${seconds.toFixed(1)} s`);
      assert.match(sh(docker, ['logs', container], { quiet: true }).stderr, /jobs cancelled/);
      sh(docker, ['start', container], { quiet: true });
      await serving(call);
      assert.equal((await expectStatus(await call(`/api/meshes/${id}`), 200)).id, id);
      assert.deepEqual(
        (await expectStatus(await call(`/api/meshes/${id}/spectra/cotan`), 200)).eigenvalues,
        eigenvalues,
      );
      const response = await call(`/api/meshes/${id}/filter`, {
        ...post({ type: 'lowpass', k: 10 }),
        headers: { Accept: 'application/octet-stream' },
      });
      assert.deepEqual(Buffer.from(await response.arrayBuffer()), filtered);
      await expectStatus(await call(`/api/meshes/${bigId}/spectra/cotan`), 404); // cancelled: nothing stored
      const files = dockerOut('exec', container, 'ls', '/data/spectra')
        .split(/\s+/)
        .filter(Boolean);
      assert.deepEqual(files.sort(), [`${id}.cotan.voronoi.basis`, `${id}.cotan.voronoi.json`]);
      sh(docker, ['rm', '-f', container], { quiet: true });
    },
  );

  await step('compose replicas profile: two replicas on one volume behind nginx', async () => {
    const proxyPort = await freePort();
    const tokenFile = path.join(work, 'lapmesh.token');
    fs.writeFileSync(tokenFile, `${token}\n`, { mode: 0o644 });
    composeEnv = {
      LAPMESH_IMAGE: image,
      LAPMESH_PROXY_IMAGE: proxyImage,
      LAPMESH_PROXY_PORT: String(proxyPort),
      LAPMESH_TOKEN_SECRET: tokenFile,
      LAPMESH_MEMORY: '2g',
      LAPMESH_CACHE_MB: '256',
    };
    const composeArgs = [
      '-p',
      project,
      '-f',
      path.join(src, 'docker/compose.yaml'),
      '--profile',
      'replicas',
    ];
    sh(compose[0], [...compose.slice(1), ...composeArgs, 'up', '-d', '--no-build', 'proxy'], {
      env: composeEnv,
      quiet: true,
    });
    const viaProxy = api(`http://127.0.0.1:${proxyPort}`);
    await serving(viaProxy);
    const uploaded = await expectStatus(
      await viaProxy('/api/meshes?name=spot_low_resolution.obj', { method: 'POST', body: mesh }),
      201,
    );
    // Round robin: consecutive requests reach both replicas; each sees the upload.
    for (let i = 0; i < 4; ++i)
      assert.equal(
        (await expectStatus(await viaProxy(`/api/meshes/${uploaded.id}`), 200)).id,
        uploaded.id,
      );
    // The same spectrum requested twice: a job on each replica (both are pid 1 in their
    // containers), followed through the proxy wherever it runs; one valid basis file results.
    const request = post({ laplacian: 'cotan', k: 40 });
    const jobs = await Promise.all(
      [0, 1].map(
        async () =>
          (await expectStatus(await viaProxy(`/api/meshes/${uploaded.id}/spectra`, request), 202))
            .job,
      ),
    );
    await Promise.all(jobs.map((job) => finishedJob(viaProxy, job)));
    const answers = [];
    for (let i = 0; i < 4; ++i)
      answers.push(
        (await expectStatus(await viaProxy(`/api/meshes/${uploaded.id}/spectra/cotan`), 200))
          .eigenvalues,
      );
    assert.ok(answers.every((a) => JSON.stringify(a) === JSON.stringify(answers[0])));
    assert.equal(answers[0].length, 40);
    const replica = dockerOut(
      'ps',
      '-q',
      '--filter',
      `label=com.docker.compose.project=${project}`,
      '--filter',
      'label=com.docker.compose.service=replica-2',
    );
    const files = dockerOut('exec', replica, 'ls', '-a', '/data/spectra')
      .split(/\s+/)
      .filter((f) => f && !f.startsWith('.'));
    assert.deepEqual(files.sort(), [
      `${uploaded.id}.cotan.voronoi.basis`,
      `${uploaded.id}.cotan.voronoi.json`,
    ]);
    for (let i = 0; i < 4; ++i)
      assert.equal(
        (await viaProxy(`/api/meshes/${uploaded.id}/filter`, post({ type: 'lowpass', k: 10 })))
          .status,
        200,
      );
    assert.equal((await viaProxy(`/api/meshes/${uploaded.id}`, { method: 'DELETE' })).status, 204);
    for (let i = 0; i < 4; ++i)
      await expectStatus(await viaProxy(`/api/meshes/${uploaded.id}`), 404);
    await expectStatus(await viaProxy('/api/jobs/0123456789abcdef0123456789abcdef'), 404);
    sh(compose[0], [...compose.slice(1), ...composeArgs, 'down', '-v'], {
      env: composeEnv,
      quiet: true,
    });
  });
  console.log(`# container test: ${((Date.now() - started) / 1000).toFixed(0)} s in all`);
} finally {
  cleanup();
}
