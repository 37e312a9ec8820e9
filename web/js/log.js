// The Log panel (one line per request, notes), the error banner and the token prompt.
import { $ } from './dom.js';

const logList = $('log');

// Counts for the tests and bench/bench_page.mjs: lines logged, token prompts, and the server
// times (Server-Timing) of filter, edit and eigenvector requests.
export const logStats = { count: 0, tokenPrompts: 0, serverMs: { filter: [], edit: [], eig: [] } };

// One request: {method, path, status, serverMs, totalMs, bytes, error} (api.js).
export function log({ method, path, status, serverMs: server, totalMs, bytes, error }) {
  const kind = path.includes('/filter')
    ? 'filter'
    : path.includes('/edit')
      ? 'edit'
      : path.includes('/eigenvectors/')
        ? 'eig'
        : null;
  const serverMs = logStats.serverMs;
  if (kind && server !== undefined && serverMs[kind].length < 1000) serverMs[kind].push(server);
  const li = document.createElement('li');
  const parts = [
    `${method} ${path.replace(/[0-9a-f]{32}/, (id) => id.slice(0, 6) + '…')}`,
    String(status),
  ];
  if (server !== undefined) parts.push(`server ${server.toFixed(1)} ms`);
  if (totalMs !== undefined) parts.push(`total ${totalMs.toFixed(1)} ms`);
  if (bytes) parts.push(bytes > 10240 ? `${(bytes / 1024).toFixed(0)} kB` : `${bytes} B`);
  if (error) {
    parts.push(error);
    li.className = 'error';
  }
  li.textContent = parts.join(' · ');
  logList.prepend(li);
  while (logList.children.length > 200) logList.lastChild.remove();
  ++logStats.count;
}

// The newest line's text.
export const lastLine = () => logList.firstChild.textContent;

export function note(text, isError = false) {
  const li = document.createElement('li');
  li.textContent = text;
  if (isError) li.className = 'error';
  logList.prepend(li);
}

// A server's message for a person: without the prefixes naming the part of the server that
// wrote it ("spectrum: …"), since the page says what failed itself.
export const plain = (message) => String(message).replace(/^(?:[a-z_]+: )+/i, '');

export function showError(message) {
  // Whatever a server message still carries: no routes, no prefix said twice.
  message = String(message)
    .replace(/:? ?(?:GET|POST|PUT|DELETE) \/api\/\S*/g, '')
    .replace(/\b([\w ]+: )\1+/g, '$1');
  $('banner-text').textContent = message;
  $('banner').hidden = false;
  note(message, true);
}
export function clearError() {
  $('banner').hidden = true;
}
$('banner-close').addEventListener('click', clearError);

// Resolves with the token the user types; one prompt at a time.
let tokenPromise = null;
export function askToken(reason) {
  if (tokenPromise) return tokenPromise;
  ++logStats.tokenPrompts;
  const dialog = $('token-dialog');
  $('token-reason').textContent = reason;
  $('token-input').value = '';
  tokenPromise = new Promise((resolve) => {
    $('token-form').onsubmit = () => {
      const token = $('token-input').value.trim();
      tokenPromise = null;
      resolve(token);
    };
  });
  dialog.showModal();
  return tokenPromise;
}
