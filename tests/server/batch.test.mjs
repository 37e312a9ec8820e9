// The batch job array's per-index command (scripts/batch_item.sh, what the Slurm array and the
// Kubernetes Indexed Job run), run here for a few indices as a scheduler would: each writes the
// spectrum, the basis and the filtered mesh of its line of the list, a repeated task does
// nothing, and a bad index fails with status 2 and writes nothing.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { spawnSync } from 'node:child_process';
import fs from 'node:fs';
import path from 'node:path';
import { binary, sourceDir, testDataDir, tempDir, serverEnv } from './harness.mjs';

const script = path.join(sourceDir, 'scripts', 'batch_item.sh');
const names = ['spot_low_resolution', 'hand_lowres', 'fandisk'];

function item(index, list, out) {
  return spawnSync(script, [String(index), list, out], {
    encoding: 'utf8',
    env: { ...serverEnv, LAPMESH: binary, LAPMESH_K: '12', LAPMESH_LOWPASS: '8' },
  });
}
const vertexLines = (text) => text.split('\n').filter((line) => line.startsWith('v ')).length;

test('the per-index command of the job array, for indices 0-2, then repeated, then out of range', () => {
  const dir = tempDir();
  const meshes = path.join(dir, 'meshes');
  fs.mkdirSync(meshes);
  for (const name of names)
    fs.copyFileSync(
      path.join(testDataDir, 'meshes', `${name}.obj`),
      path.join(meshes, `${name}.obj`),
    );
  const list = path.join(dir, 'meshes.txt');
  fs.writeFileSync(list, names.map((name) => `meshes/${name}.obj\n`).join('')); // relative to the list
  const out = path.join(dir, 'results');
  for (const [index, name] of names.entries()) {
    const run = item(index, list, out);
    assert.equal(run.status, 0, run.stderr);
    const spectrum = JSON.parse(fs.readFileSync(path.join(out, `${name}.spectrum.json`), 'utf8'));
    assert.equal(spectrum.eigenvalues.length, 12);
    assert.ok(
      Math.abs(spectrum.eigenvalues[0]) < 1e-8,
      'the first eigenvalue of a connected mesh is 0',
    );
    assert.ok(
      spectrum.eigenvalues.every((value, i) => i === 0 || value >= spectrum.eigenvalues[i - 1]),
    );
    // The filtered mesh is what `lapmesh filter` makes from the saved basis.
    const expected = path.join(dir, `${name}.expected.obj`);
    const direct = spawnSync(
      binary,
      [
        'filter',
        path.join(meshes, `${name}.obj`),
        '--type',
        'lowpass',
        '--k',
        '8',
        '--basis',
        path.join(out, `${name}.basis`),
        '--out',
        expected,
      ],
      { encoding: 'utf8' },
    );
    assert.equal(direct.status, 0, direct.stderr);
    const filtered = fs.readFileSync(path.join(out, `${name}.lowpass.obj`), 'utf8');
    assert.equal(filtered, fs.readFileSync(expected, 'utf8'));
    assert.ok(vertexLines(filtered) > 0);
  }
  assert.deepEqual(
    fs.readdirSync(out).sort(),
    names.flatMap((n) => [`${n}.basis`, `${n}.lowpass.obj`, `${n}.spectrum.json`]).sort(),
  );
  // A requeued task finds its outputs and leaves them as they are.
  const before = fs.statSync(path.join(out, 'fandisk.basis')).mtimeMs;
  const again = item(2, list, out);
  assert.equal(again.status, 0, again.stderr);
  assert.match(again.stdout, /already done/);
  assert.equal(fs.statSync(path.join(out, 'fandisk.basis')).mtimeMs, before);
  for (const bad of [3, 'x']) {
    const run = item(bad, list, out);
    assert.equal(run.status, 2, run.stderr);
  }
  assert.equal(fs.readdirSync(out).length, 9, 'nothing written by the failed tasks');
});
