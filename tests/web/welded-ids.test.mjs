// The page's reading of _WELDED_ID (web/js/skins.js weldedIds): VEC2 of UNSIGNED_SHORT, low half
// then high half, exact for ids a float32 cannot hold (2^24 + 1 rounds to 2^24 there), all ones
// for a vertex without a welded vertex. Plain Node: the decoding needs no browser.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { weldedIds } from '../../web/js/skins.js';

test('welded ids beyond 2^24 decode exactly, and all ones is none', () => {
  const ids = [0, 1, 65535, 65536, 2 ** 24 + 1, 0x12345679, 2 ** 31 - 1, 2 ** 32 - 2];
  assert.notEqual(Math.fround(2 ** 24 + 1), 2 ** 24 + 1); // what the float attribute lost
  const halves = new Uint16Array(2 * (ids.length + 1));
  ids.forEach((id, v) => halves.set([id % 65536, Math.floor(id / 65536)], 2 * v));
  halves.set([0xffff, 0xffff], 2 * ids.length);
  assert.deepEqual(Array.from(weldedIds(halves)), [...ids, -1]);
  // The halves as the server writes them (tests/io/test_layout.cpp checks the same ids there).
  assert.deepEqual(
    Array.from(weldedIds(Uint16Array.from([1, 0x0100, 0x5679, 0x1234, 0xffff, 0x7fff]))),
    [2 ** 24 + 1, 0x12345679, 2 ** 31 - 1],
  );
});
