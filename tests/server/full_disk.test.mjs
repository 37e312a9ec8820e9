// A full disk (issue 11, item 11): a 507 that names no path, nothing left behind, and a computed
// spectrum kept in memory rather than thrown away. The data dir is a small tmpfs, which needs
// root (mount); elsewhere the test is skipped.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { execFileSync } from 'node:child_process';
import fs from 'node:fs';
import path from 'node:path';
import {
  startServer,
  client,
  json,
  expectError,
  upload,
  meshBytes,
  tempDir,
  waitForJob,
} from './harness.mjs';

function mountSmallDisk() {
  const dir = tempDir();
  try {
    execFileSync('mount', ['-t', 'tmpfs', '-o', 'size=4m', 'tmpfs', dir], { stdio: 'pipe' });
    return dir;
  } catch (error) {
    fs.rmSync(dir, { recursive: true, force: true });
    return null;
  }
}
const probe = mountSmallDisk();
if (probe) {
  execFileSync('umount', [probe]);
  fs.rmSync(probe, { recursive: true, force: true });
}

// Fills the disk but for about `free` bytes (tmpfs counts whole pages).
function fill(dir, free) {
  const filler = path.join(dir, 'filler');
  const fd = fs.openSync(filler, 'w');
  const chunk = Buffer.alloc(64 << 10, 1);
  let size = 0;
  try {
    for (let i = 0; i < 1000; ++i) size += fs.writeSync(fd, chunk);
  } catch (error) {
    assert.equal(error.code, 'ENOSPC');
  } finally {
    fs.closeSync(fd);
  }
  fs.truncateSync(filler, Math.max(0, size - free));
  return filler;
}

const leftovers = (dir) =>
  ['meshes', 'spectra'].flatMap((sub) =>
    fs.readdirSync(path.join(dir, sub)).filter((name) => name.endsWith('.tmp')),
  );

test(
  'a full disk is a 507 that leaves nothing behind, and a computed basis stays served',
  { skip: !probe && 'cannot mount a tmpfs here (needs root): the full-disk test is skipped' },
  async () => {
    const dataDir = mountSmallDisk();
    let server;
    try {
      server = await startServer({ dataDir });
      const api = client(server);
      const hand = await upload(api, 'hand_lowres.obj');
      const filler = fill(dataDir, 48 << 10);

      // An upload that does not fit: 507, no path in the message, no temporary file, no sidecar.
      const response = await api('/api/meshes?name=fandisk.obj', {
        method: 'POST',
        body: meshBytes('fandisk.obj'),
      });
      const error = await expectError(response, 507, 'insufficient_storage');
      assert.doesNotMatch(error.message, /\//);
      assert.deepEqual(leftovers(dataDir), []);
      assert.deepEqual(fs.readdirSync(path.join(dataDir, 'meshes')).sort(), [
        `${hand.id}.json`,
        `${hand.id}.mesh`,
      ]);
      assert.match(server.stderr(), /POST \/api\/meshes: .*No space left on device/);
      assert.deepEqual(
        (await json(await api('/api/meshes'), 200)).meshes.map((m) => m.id),
        [hand.id],
      );

      // A spectrum whose basis (810 x 60 doubles, 389 KB) does not fit: done, served from memory.
      const started = await json(
        await api(`/api/meshes/${hand.id}/spectra`, {
          method: 'POST',
          body: JSON.stringify({ laplacian: 'cotan', k: 60 }),
        }),
        202,
      );
      const job = await waitForJob(api, started.job.url);
      assert.equal(job.state, 'done', job.message);
      assert.match(job.message, /not saved: the server's disk is full/);
      const spectrum = await json(await api(job.result_url), 200);
      assert.equal(spectrum.k, 60);
      assert.equal(spectrum.complete, true);
      assert.equal(spectrum.persisted, false);
      assert.equal(
        (await json(await api(`/api/meshes/${hand.id}/spectra/cotan/eigenvectors/59`), 200)).values
          .length,
        810,
      );
      const lowpass = await api(`/api/meshes/${hand.id}/filter`, {
        method: 'POST',
        body: JSON.stringify({ type: 'lowpass', k: 30 }),
        headers: { Accept: 'application/octet-stream' },
      });
      assert.equal(lowpass.status, 200);
      assert.deepEqual(leftovers(dataDir), []);
      assert.deepEqual(fs.readdirSync(path.join(dataDir, 'spectra')), []);
      // Asking again answers the kept spectrum rather than computing it again.
      assert.equal(
        (
          await json(
            await api(`/api/meshes/${hand.id}/spectra`, {
              method: 'POST',
              body: JSON.stringify({ laplacian: 'cotan', k: 40 }),
            }),
            200,
          )
        ).persisted,
        false,
      );

      // Space freed: uploads work again.
      fs.rmSync(filler);
      await json(
        await api('/api/meshes?name=fandisk.obj', {
          method: 'POST',
          body: meshBytes('fandisk.obj'),
        }),
        201,
      );
    } finally {
      if (server) await server.stop();
      execFileSync('umount', [dataDir]);
      fs.rmSync(dataDir, { recursive: true, force: true });
    }
  },
);
