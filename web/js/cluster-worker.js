// Builds a mesh's coarse surface (cluster.js) off the page's thread: the positions, the index and
// the cell count in, the coarse index out (its buffer handed over) with the build's id.
import { clusterIndex } from './cluster.js';

self.onmessage = ({ data: { id, positions, index, wanted } }) => {
  const coarse = clusterIndex(positions, index, wanted);
  self.postMessage({ id, index: coarse }, [coarse.buffer]);
};
