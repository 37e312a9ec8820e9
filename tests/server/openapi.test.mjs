// Keeps proto/openapi.yaml true: the server's route table equals the spec's paths, and every
// answer (success and error) has a status the spec lists and exactly the fields its schema names.
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import fs from 'node:fs';
import path from 'node:path';
import YAML from 'yaml';
import { sourceDir, startServer, client, json, upload, waitForJob } from './harness.mjs';

const spec = YAML.parse(fs.readFileSync(path.join(sourceDir, 'proto', 'openapi.yaml'), 'utf8'));
const methods = ['get', 'post', 'delete', 'put', 'patch'];

function resolve(node) {
  while (node && node.$ref) {
    node = node.$ref
      .replace(/^#\//, '')
      .split('/')
      .reduce((n, key) => n[key], spec);
  }
  return node;
}

// Checks a JSON value against the subset of JSON Schema the spec uses; `where` names the place.
function check(value, schemaNode, where) {
  const schema = resolve(schemaNode);
  if (schema.oneOf) {
    const fits = schema.oneOf.filter((s) => {
      try {
        check(value, s, where);
        return true;
      } catch {
        return false;
      }
    });
    assert.equal(fits.length, 1, `${where}: matches ${fits.length} of oneOf`);
    return;
  }
  if (schema.enum)
    assert.ok(schema.enum.includes(value), `${where}: ${JSON.stringify(value)} not in enum`);
  switch (schema.type) {
    case 'object': {
      assert.ok(
        value && typeof value === 'object' && !Array.isArray(value),
        `${where}: not an object`,
      );
      const properties = schema.properties ?? {};
      for (const key of schema.required ?? [])
        assert.ok(key in value, `${where}: required field "${key}" missing`);
      for (const [key, item] of Object.entries(value)) {
        assert.ok(key in properties, `${where}: field "${key}" is not in the spec`);
        check(item, properties[key], `${where}.${key}`);
      }
      break;
    }
    case 'array':
      assert.ok(Array.isArray(value), `${where}: not an array`);
      if (schema.minItems !== undefined)
        assert.ok(value.length >= schema.minItems, `${where}: too short`);
      if (schema.maxItems !== undefined)
        assert.ok(value.length <= schema.maxItems, `${where}: too long`);
      value.forEach((item, i) => check(item, schema.items, `${where}[${i}]`));
      break;
    case 'string':
      assert.equal(typeof value, 'string', `${where}: not a string`);
      if (schema.pattern) assert.match(value, new RegExp(schema.pattern), where);
      break;
    case 'integer':
      assert.ok(Number.isInteger(value), `${where}: not an integer`);
      break;
    case 'number':
      assert.equal(typeof value, 'number', `${where}: not a number`);
      break;
    default:
      break;
  }
}

// Compares one answer with the spec's entry for (method, path).
async function conforms(method, specPath, response) {
  const operation = spec.paths[specPath][method.toLowerCase()];
  const status = String(response.status);
  assert.ok(
    status in operation.responses,
    `${method} ${specPath} answered ${status}, which the spec does not list`,
  );
  const declared = resolve(operation.responses[status]);
  const body = Buffer.from(await response.arrayBuffer());
  if (!declared.content) {
    assert.equal(
      body.length,
      0,
      `${method} ${specPath} ${status}: a body the spec does not describe`,
    );
    return;
  }
  const type = (response.headers.get('content-type') ?? '').split(';')[0];
  assert.ok(
    type in declared.content,
    `${method} ${specPath} ${status}: content type ${type} not in the spec`,
  );
  if (type === 'application/json') {
    check(
      JSON.parse(body.toString('utf8')),
      declared.content[type].schema,
      `${method} ${specPath} ${status}`,
    );
  }
}

// A JSON request the server accepted must fit the spec's request schema: the spec names every
// field the server takes.
function requestConforms(method, specPath, init, response) {
  const body = resolve(spec.paths[specPath][method.toLowerCase()].requestBody)?.content?.[
    'application/json'
  ];
  if (!body || response.status >= 300) return;
  check(JSON.parse(init.body), body.schema, `${method} ${specPath} request`);
}

let server;
let api;
let mesh;
before(async () => {
  server = await startServer();
  api = client(server);
  mesh = await upload(api, 'spot_low_resolution.obj');
});
after(async () => {
  await server.stop();
});

test('the server answers exactly the routes the spec describes', async () => {
  const specRoutes = Object.entries(spec.paths)
    .filter(([, item]) => !item.get?.['x-static'])
    .flatMap(([p, item]) => methods.filter((m) => item[m]).map((m) => `${m.toUpperCase()} ${p}`))
    .sort();
  const { routes } = await json(await api('/api'), 200);
  const serverRoutes = routes.map((r) => `${r.method} ${r.path}`).sort();
  assert.deepEqual(serverRoutes, specRoutes);
});

test('the spec lists 503 on exactly the routes that wait for a slot', async () => {
  // The cheap answers take no work slot and read no body (http/routes.cpp, Cost::cheap); every
  // other route may find no slot in time (busy) or be over a limit (overloaded, over_time_limit).
  const cheap = ['GET /api', 'GET /api/health', 'GET /api/openapi.yaml', 'GET /metrics'];
  const { routes } = await json(await api('/api'), 200);
  for (const { method, path: route } of routes) {
    const listed = '503' in spec.paths[route][method.toLowerCase()].responses;
    assert.equal(listed, !cheap.includes(`${method} ${route}`), `${method} ${route}: 503 listed`);
  }
});

test('every answer matches the spec: status, content type and fields', async () => {
  const id = mesh.id;
  const missing = '0'.repeat(32);
  const post = (body) => ({
    method: 'POST',
    body: typeof body === 'string' ? body : JSON.stringify(body),
  });
  const jsonAccept = (body) => ({ ...post(body), headers: { Accept: 'application/json' } });
  const dragOf = (vertex) => ({
    method: 'laplacian',
    roi: { center: vertex, radius: 0.3 },
    handles: [{ vertex, position: [0, 0, 0] }],
  });
  // Each spec route with the requests that exercise its answers; the test fails if a spec route
  // has none, so a new route cannot skip this check.
  const spectrum = await (
    await api(`/api/meshes/${id}/spectra`, post({ laplacian: 'graph', k: 8 }))
  ).json();
  const jobUrl = spectrum.job ? spectrum.job.url : null;
  if (jobUrl) await waitForJob(api, jobUrl);
  const jobId = jobUrl ? jobUrl.split('/').pop() : missing;
  const cases = {
    'GET /api': [['/api']],
    'GET /api/health': [['/api/health']],
    'GET /api/openapi.yaml': [['/api/openapi.yaml']],
    'POST /api/meshes': [
      ['/api/meshes', { method: 'POST', body: 'v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n' }],
      ['/api/meshes', { method: 'POST', body: 'v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n' }],
      ['/api/meshes', { method: 'POST', body: 'garbage' }],
    ],
    'GET /api/meshes': [['/api/meshes']],
    'GET /api/meshes/{id}': [[`/api/meshes/${id}`], [`/api/meshes/${missing}`]],
    'DELETE /api/meshes/{id}': [[`/api/meshes/${missing}`, { method: 'DELETE' }]],
    'GET /api/meshes/{id}/mesh.glb': [
      [`/api/meshes/${id}/mesh.glb`],
      [`/api/meshes/${id}/mesh.glb?draco=1`],
      [`/api/meshes/${id}/mesh.glb?qp=99`],
      [`/api/meshes/${missing}/mesh.glb`],
    ],
    'GET /api/meshes/{id}/mesh.obj': [
      [`/api/meshes/${id}/mesh.obj`],
      [`/api/meshes/${missing}/mesh.obj`],
    ],
    'GET /api/meshes/{id}/operators/{laplacian}/laplacian.mtx': [
      [`/api/meshes/${id}/operators/cotan/laplacian.mtx`],
      [`/api/meshes/${id}/operators/x/laplacian.mtx`],
    ],
    'GET /api/meshes/{id}/operators/{laplacian}/mass.mtx': [
      [`/api/meshes/${id}/operators/graph/mass.mtx`],
      [`/api/meshes/${missing}/operators/graph/mass.mtx`],
    ],
    'POST /api/meshes/{id}/spectra': [
      [`/api/meshes/${id}/spectra`, post({ laplacian: 'graph', k: 8 })],
      [`/api/meshes/${id}/spectra`, post({ k: 0 })],
      [`/api/meshes/${id}/spectra`, post('{')],
    ],
    'GET /api/meshes/{id}/spectra/{laplacian}': [
      [`/api/meshes/${id}/spectra/graph`],
      [`/api/meshes/${id}/spectra/cotan?mass=barycentric`],
    ],
    'GET /api/meshes/{id}/spectra/{laplacian}/eigenvectors/{i}': [
      [`/api/meshes/${id}/spectra/graph/eigenvectors/1`],
      [
        `/api/meshes/${id}/spectra/graph/eigenvectors/1`,
        { headers: { Accept: 'application/octet-stream' } },
      ],
      [`/api/meshes/${id}/spectra/graph/eigenvectors/99`],
    ],
    'GET /api/meshes/{id}/spectra/{laplacian}/eigenvectors/{i}.glb': [
      [`/api/meshes/${id}/spectra/graph/eigenvectors/1.glb`],
      [`/api/meshes/${id}/spectra/graph/eigenvectors/x.glb`],
    ],
    'GET /api/jobs/{id}': [[`/api/jobs/${jobId}`], [`/api/jobs/${missing}`]],
    'DELETE /api/jobs/{id}': [
      [`/api/jobs/${jobId}`, { method: 'DELETE' }],
      [`/api/jobs/${missing}`, { method: 'DELETE' }],
    ],
    'POST /api/meshes/{id}/filter': [
      [`/api/meshes/${id}/filter`, jsonAccept({ type: 'taubin', iterations: 2 })],
      [`/api/meshes/${id}/filter`, post({ type: 'taubin', iterations: 2 })],
      [
        `/api/meshes/${id}/filter`,
        { ...post({ type: 'taubin' }), headers: { Accept: 'application/octet-stream' } },
      ],
      [`/api/meshes/${id}/filter`, jsonAccept({ type: 'lowpass', k: 4, laplacian: 'graph' })],
      [`/api/meshes/${id}/filter`, jsonAccept({ type: 'heat', t: 1, mass: 'barycentric' })],
      [
        `/api/meshes/${id}/filter`,
        jsonAccept({ type: 'laplacian_implicit', weights: 'cotan', t: 1e-3, iterations: 2 }),
      ],
      [`/api/meshes/${id}/filter`, jsonAccept({ type: 'laplacian_implicit', lambda: 1e-3 })],
      [`/api/meshes/${id}/filter`, post({ type: 'nope' })],
      [`/api/meshes/${id}/filter`, post('[')],
    ],
    'POST /api/meshes/{id}/edit': [
      [`/api/meshes/${id}/edit`, jsonAccept({ method: 'stretch', axis: 'y', rate: 0.2 })],
      [`/api/meshes/${id}/edit`, jsonAccept({ ...dragOf(1), answer: 'roi' })],
      [
        `/api/meshes/${id}/edit`,
        {
          ...post({ ...dragOf(1), answer: 'roi' }),
          headers: { Accept: 'application/octet-stream' },
        },
      ],
      [
        `/api/meshes/${id}/edit`,
        jsonAccept({ ...dragOf(1), method: 'arap', iterations: 2, drag: 'frame-1' }),
      ],
      [`/api/meshes/${id}/edit`, post({ ...dragOf(1), answer: 'roi' })],
      [`/api/meshes/${id}/edit`, jsonAccept({ ...dragOf(1), drag: '' })],
      [`/api/meshes/${id}/edit`, post({ method: 'twist' })],
    ],
    'POST /api/meshes/{id}/roi': [
      [`/api/meshes/${id}/roi`, post({ center: 1, radius: 0.3 })],
      [
        `/api/meshes/${id}/roi`,
        { ...post({ center: 1, radius: 0.3 }), headers: { Accept: 'application/octet-stream' } },
      ],
      [`/api/meshes/${id}/roi`, post({ center: 1 })],
      [`/api/meshes/${id}/roi`, post('[')],
      [`/api/meshes/${missing}/roi`, post({ center: 1, radius: 0.3 })],
    ],
    'GET /metrics': [['/metrics']],
    // The static files: the page, the two allowlisted packages (nothing else of node_modules),
    // the samples.
    'GET /{path}': [['/'], ['/js/app.js'], ['/style.css'], ['/nope.html']],
    'GET /vendor/{package}/{path}': [
      ['/vendor/three/build/three.module.js'],
      ['/vendor/three/examples/jsm/libs/draco/draco_decoder.wasm'],
      ['/vendor/three-mesh-bvh/build/index.module.js'],
      ['/vendor/yaml/package.json'],
      ['/vendor/three/nope.js'],
    ],
    'GET /samples/{file}': [['/samples/spot_low_resolution.obj'], ['/samples/nope.obj']],
  };
  for (const [specPath, item] of Object.entries(spec.paths)) {
    for (const method of methods.filter((m) => item[m])) {
      const key = `${method.toUpperCase()} ${specPath}`;
      assert.ok(cases[key], `no request exercises ${key}`);
      for (const [url, init] of cases[key]) {
        const response = await api(url, init);
        assert.ok(
          response.status < 500 || response.status === 503,
          `${key} ${url}: ${response.status}`,
        );
        requestConforms(method.toUpperCase(), specPath, init, response);
        await conforms(method.toUpperCase(), specPath, response);
      }
    }
  }
  for (const key of Object.keys(cases)) {
    const [method, specPath] = key.split(' ');
    assert.ok(spec.paths[specPath]?.[method.toLowerCase()], `${key} is tested but not in the spec`);
  }
});
