// The page's HTTP client: bearer token (asked once, kept in sessionStorage, asked again on 401),
// one log line per request (status, server time from Server-Timing, total time), errors carrying
// the server's own message.

const TOKEN_KEY = 'lapmesh-token';

export class ApiError extends Error {
  constructor(status, code, message) {
    super(message);
    this.status = status;
    this.code = code;
  }
}

export class Api {
  // log(entry): {method, path, status, serverMs, totalMs, bytes, error}
  // askToken(reason): resolves with a token typed by the user.
  constructor({ log, askToken }) {
    this.log = log;
    this.askToken = askToken;
    this.token = sessionStorage.getItem(TOKEN_KEY) || '';
    this.requests = 0; // total sent, for tests
  }

  headers(extra = {}) {
    const headers = { ...extra };
    if (this.token) headers.Authorization = `Bearer ${this.token}`;
    return headers;
  }

  async setToken(reason) {
    this.token = await this.askToken(reason);
    sessionStorage.setItem(TOKEN_KEY, this.token);
  }

  // Sends a request; answers {response, body} where body follows `as` ('json', 'arraybuffer',
  // 'text'). Throws ApiError with the server's message on a non-2xx answer.
  async request(method, path, { body, accept, as = 'json', allowStatus = [] } = {}) {
    for (let attempt = 0; attempt < 5; ++attempt) {
      const headers = this.headers(accept ? { Accept: accept } : {});
      let payload = body;
      if (
        body !== undefined &&
        !(body instanceof Blob) &&
        !(body instanceof ArrayBuffer) &&
        !(body instanceof FormData)
      ) {
        headers['Content-Type'] = 'application/json';
        payload = JSON.stringify(body);
      }
      const start = performance.now();
      ++this.requests;
      let response;
      try {
        const init = { method, headers, body: payload };
        response = await (as === 'arraybuffer' ? fetchWhole(path, init) : fetch(path, init));
      } catch (error) {
        this.log({
          method,
          path,
          status: 0,
          totalMs: performance.now() - start,
          error: `network error: ${error.message}`,
        });
        throw new ApiError(0, 'network', `cannot reach the server (${error.message})`);
      }
      if (response.status === 401) {
        const { message } = await errorOf(response);
        this.log({ method, path, status: 401, totalMs: performance.now() - start, error: message });
        await this.setToken(
          this.token
            ? 'The token was not accepted; try again.'
            : 'This server needs an access token.',
        );
        continue;
      }
      const ok = response.ok || allowStatus.includes(response.status);
      let result;
      let bytes;
      if (!ok) {
        const { message, code } = await errorOf(response);
        this.log({
          method,
          path,
          status: response.status,
          totalMs: performance.now() - start,
          serverMs: serverTiming(response),
          error: message,
        });
        throw new ApiError(response.status, code, message);
      }
      if (as === 'arraybuffer') {
        result = await response.arrayBuffer();
        bytes = result.byteLength;
      } else if (as === 'text') {
        result = await response.text();
        bytes = result.length;
      } else {
        const text = await response.text();
        bytes = text.length;
        result = text ? JSON.parse(text) : null;
      }
      this.log({
        method,
        path,
        status: response.status,
        totalMs: performance.now() - start,
        serverMs: serverTiming(response),
        bytes,
      });
      return { response, body: result };
    }
    throw new ApiError(401, 'unauthorized', 'no valid token');
  }

  // Uploads a file with progress (fetch has no upload progress, XMLHttpRequest does), welded as
  // `weld` says ('exact', 'off' or a tolerance; the upload's weld parameter).
  upload(file, name, onProgress, weld = 'exact') {
    const path = `/api/meshes?name=${encodeURIComponent(name)}&weld=${encodeURIComponent(weld)}`;
    const send = () =>
      new Promise((resolve, reject) => {
        const xhr = new XMLHttpRequest();
        const start = performance.now();
        xhr.open('POST', path);
        if (this.token) xhr.setRequestHeader('Authorization', `Bearer ${this.token}`);
        xhr.responseType = 'text';
        xhr.upload.onprogress = (event) => {
          if (event.lengthComputable) onProgress(event.loaded / event.total);
        };
        xhr.onerror = () => {
          this.log({
            method: 'POST',
            path,
            status: 0,
            totalMs: performance.now() - start,
            error: 'network error',
          });
          reject(new ApiError(0, 'network', 'the upload failed (network error)'));
        };
        xhr.onload = () => {
          const timing = /dur=([\d.]+)/.exec(xhr.getResponseHeader('Server-Timing') || '');
          const entry = {
            method: 'POST',
            path,
            status: xhr.status,
            totalMs: performance.now() - start,
            serverMs: timing ? Number(timing[1]) : undefined,
            bytes: file.size,
          };
          let body = null;
          try {
            body = JSON.parse(xhr.responseText);
          } catch {
            /* not JSON */
          }
          if (xhr.status === 200 || xhr.status === 201) {
            this.log(entry);
            resolve(body);
            return;
          }
          const message = body?.error?.message || `HTTP ${xhr.status}`;
          this.log({ ...entry, error: message });
          reject(new ApiError(xhr.status, body?.error?.code || 'http', message));
        };
        xhr.send(file);
      });
    return (async () => {
      for (let attempt = 0; attempt < 5; ++attempt) {
        try {
          return await send();
        } catch (error) {
          if (error.status !== 401) throw error;
          await this.setToken(
            this.token
              ? 'The token was not accepted; try again.'
              : 'This server needs an access token.',
          );
        }
      }
      throw new ApiError(401, 'unauthorized', 'no valid token');
    })();
  }
}

// fetch() for an answer read whole as an ArrayBuffer (a GLB, float32 positions, an eigenvector):
// XMLHttpRequest, whose arraybuffer answers Chromium hands over several times faster than fetch's
// arrayBuffer() (docs/web.md has the figures: most of a large answer's time was there). Answers
// what request() reads of a Response: status, ok, headers.get, arrayBuffer() and text().
function fetchWhole(path, { method, headers, body }) {
  return new Promise((resolve, reject) => {
    const xhr = new XMLHttpRequest();
    xhr.open(method, path);
    for (const [name, value] of Object.entries(headers)) xhr.setRequestHeader(name, value);
    xhr.responseType = 'arraybuffer';
    xhr.onerror = () => reject(new TypeError('the connection failed'));
    xhr.onload = () =>
      resolve({
        status: xhr.status,
        ok: xhr.status >= 200 && xhr.status < 300,
        headers: { get: (name) => xhr.getResponseHeader(name) },
        arrayBuffer: async () => xhr.response,
        text: async () => new TextDecoder().decode(xhr.response),
      });
    xhr.send(body ?? null);
  });
}

function serverTiming(response) {
  const match = /dur=([\d.]+)/.exec(response.headers.get('Server-Timing') || '');
  return match ? Number(match[1]) : undefined;
}

// {message, code} of an error answer: the server's own (code: its error.code, say
// 'spectrum_required'), or the status and the start of the body.
async function errorOf(response) {
  const text = await response.text();
  try {
    const body = JSON.parse(text);
    if (body?.error?.message)
      return { message: body.error.message, code: body.error.code || 'http' };
  } catch {
    /* not JSON */
  }
  return {
    message: `HTTP ${response.status}${text ? `: ${text.slice(0, 200)}` : ''}`,
    code: 'http',
  };
}

// At most one request in flight per control; the newest value wins. submit() replaces what is
// waiting; the waiting job is sent as soon as the previous answer is in.
// `gate` (shared between controls that write the same thing) drops answers older than one
// already applied.
export class Channel {
  constructor(gate = { applied: 0, next: 0 }) {
    this.gate = gate;
    this.pending = null;
    this.inflight = false;
    this.scheduled = false;
    this.waiters = [];
    // Per applied answer, for bench/bench_page.mjs: submit (input event) to applied, and its
    // parts: waiting for the previous answer, the request (server, transfer, decode), apply.
    this.latencies = [];
    this.phases = [];
  }

  // job: {run: async () => result, apply: (result) => void, fail: (error) => void}
  submit(job) {
    job.t0 = performance.now();
    this.pending = job;
    this.schedule();
  }

  schedule() {
    if (this.scheduled || this.inflight || !this.pending) return;
    this.scheduled = true;
    // At once (after the current event handler): waiting for an animation frame costs a whole
    // frame, which on a software-rendered or busy machine is longer than the request.
    queueMicrotask(() => {
      this.scheduled = false;
      this.flush();
    });
  }

  async flush() {
    if (this.inflight || !this.pending) return;
    const job = this.pending;
    this.pending = null;
    const seq = ++this.gate.next;
    this.inflight = true;
    try {
      const sent = performance.now();
      const result = await job.run();
      if (seq > this.gate.applied) {
        this.gate.applied = seq;
        const answered = performance.now();
        job.apply(result);
        const applied = performance.now();
        this.latencies.push(applied - job.t0);
        this.phases.push({
          t0: job.t0,
          wait: sent - job.t0,
          request: answered - sent,
          apply: applied - answered,
        });
        if (this.latencies.length > 1000) {
          this.latencies.shift();
          this.phases.shift();
        }
      }
    } catch (error) {
      if (job.fail) job.fail(error);
    } finally {
      this.inflight = false;
      if (this.pending) this.schedule();
      else this.waiters.splice(0).forEach((resolve) => resolve());
    }
  }

  get busy() {
    return this.inflight || this.scheduled || this.pending !== null;
  }

  // Invalidates answers in flight (e.g. after "reset to original").
  cancel() {
    this.pending = null;
    this.gate.applied = ++this.gate.next;
  }

  idle() {
    return this.busy ? new Promise((resolve) => this.waiters.push(resolve)) : Promise.resolve();
  }
}
