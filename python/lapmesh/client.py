"""A client for `lapmesh serve` (docs/http-api.md), standard library only: NumPy is imported
only by the calls that return arrays (filter, edit, eigenvalues, eigenvector) or upload them.

Retries: a 503 that says when to come back (Retry-After) or that the job queue is full
(`overloaded`), and a connection refused, reset or closed before the answer, are retried a
bounded number of times with growing pauses; every request the client sends is safe to repeat
(uploads are content-addressed, filters and edits are computations, a spectrum request joins a
running job or finds the stored spectrum). With several base URLs (replicas over one data dir,
docs/deploy.md) a request that cannot reach one goes to the next.

Jobs: a job lives in the server that runs it. When its URL answers 404 (that server restarted, or
another replica answered), the client asks the other base URLs, then posts the spectrum request
again: the stored spectrum if it was finished meanwhile, else a new job.
"""
import http.client
import json
import os
import socket
import time
import urllib.parse

from . import _fields, _progress
from ._errors import ApiError

_RETRIED_ERRORS = (ConnectionError, http.client.RemoteDisconnected, http.client.BadStatusLine,
                   socket.timeout, TimeoutError)


class _Http:
    """Requests to one or more base URLs, each over a kept-alive connection."""

    def __init__(self, urls, token, retries, timeout):
        if isinstance(urls, str):
            urls = [urls]
        self.bases = []
        for url in urls:
            parts = urllib.parse.urlsplit(url)
            if parts.scheme not in ("http", "https") or not parts.hostname:
                raise ValueError(f"not an http(s) URL: {url!r}")
            self.bases.append(parts)
        if not self.bases:
            raise ValueError("no URL")
        self.current = 0
        self.token = token
        self.retries = retries
        self.timeout = timeout
        self.connections = {}

    def _connection(self, index):
        connection = self.connections.get(index)
        if connection is None:
            base = self.bases[index]
            kind = (http.client.HTTPSConnection if base.scheme == "https"
                    else http.client.HTTPConnection)
            connection = kind(base.hostname, base.port, timeout=self.timeout)
            self.connections[index] = connection
        return connection

    def _drop(self, index):
        connection = self.connections.pop(index, None)
        if connection is not None:
            connection.close()

    def close(self):
        for index in list(self.connections):
            self._drop(index)

    def once(self, index, method, path, body, headers):
        """One request to base `index`: (status, headers, body bytes). Raises a connection error."""
        base = self.bases[index]
        headers = dict(headers or {})
        if self.token is not None:
            headers["Authorization"] = f"Bearer {self.token}"
        connection = self._connection(index)
        try:
            connection.request(method, base.path.rstrip("/") + path, body=body, headers=headers)
            response = connection.getresponse()
            data = response.read()
        except BaseException:
            self._drop(index)
            raise
        if response.getheader("Connection", "").lower() == "close":
            self._drop(index)
        return response.status, response, data

    def request(self, method, path, body=None, headers=None, ok=(200,)):
        """(status, response, body) of a status in `ok`, after the retries; ApiError otherwise."""
        pause = 0.1
        for attempt in range(self.retries + 1):
            last = attempt == self.retries
            try:
                status, response, data = self.once(self.current, method, path, body, headers)
            except _RETRIED_ERRORS:
                if last:
                    raise
                # A connection that the server closed while idle fails at once: retry it at
                # once on a new connection; otherwise move to the next base and wait.
                self.current = (self.current + 1) % len(self.bases)
                time.sleep(pause if attempt > 0 or len(self.bases) > 1 else 0)
                pause = min(pause * 2, 2.0)
                continue
            if status in ok:
                return status, response, data
            error = _api_error(status, data)
            retry_after = response.getheader("Retry-After")
            if status == 503 and (retry_after or error.code == "overloaded") and not last:
                try:
                    wait = float(retry_after) if retry_after else pause
                except ValueError:
                    wait = pause
                time.sleep(min(max(wait, 0.0), 30.0))
                pause = min(pause * 2, 2.0)
                continue
            raise error
        raise AssertionError("unreachable")

    def json(self, method, path, payload=None, ok=(200,)):
        body = None if payload is None else payload.encode()
        headers = {"Accept": "application/json"}
        if body is not None:
            headers["Content-Type"] = "application/json"
        status, _, data = self.request(method, path, body, headers, ok)
        return status, (json.loads(data) if data else None)


def _api_error(status, data):
    try:
        error = json.loads(data)["error"]
        return ApiError(status, error["code"], error["message"])
    except (ValueError, KeyError, TypeError):
        text = data[:200].decode("utf-8", "replace")
        return ApiError(status, "http_error", text or http.client.responses.get(status, ""))


def _float32_rows(data, columns=3):
    import numpy as np

    return np.frombuffer(data, dtype="<f4").reshape(-1, columns)


def _obj_bytes(V, F):
    """An OBJ file of the arrays (17 significant digits, so doubles round-trip)."""
    import numpy as np

    V = np.asarray(V, dtype=np.float64)
    F = np.asarray(F)
    if V.ndim != 2 or V.shape[1] != 3 or F.ndim != 2 or F.shape[1] != 3:
        raise ValueError("upload((V, F)) needs V n x 3 and F m x 3")
    lines = ["v %.17g %.17g %.17g" % tuple(row) for row in V.tolist()]
    lines += ["f %d %d %d" % tuple(row) for row in (F.astype(np.int64) + 1).tolist()]
    return ("\n".join(lines) + "\n").encode()


class Job:
    """A spectrum job on the server (GET /api/jobs/{id}): `state` and `progress` as last seen."""

    def __init__(self, mesh, request, info):
        self.mesh, self.request, self.info = mesh, request, info

    @property
    def id(self):
        return self.info["id"]

    @property
    def state(self):
        return self.info["state"]

    def refresh(self):
        """The job's state now; None when no server knows it (restarted, or lost with its
        replica)."""
        http = self.mesh.client.http
        for _ in range(len(http.bases)):
            try:
                _, self.info = http.json("GET", self.info["url"])
                return self.info
            except ApiError as e:
                if e.status != 404:
                    raise
                http.current = (http.current + 1) % len(http.bases)  # another replica's job
        return None

    def wait(self, progress=True, poll=0.2):
        """Waits until the spectrum is there and returns it (the server's Spectrum answer), with
        a progress bar (progress=True, on a terminal) or a callable taking the fraction. A job lost
        with its server is posted again (a bounded number of times)."""
        bar = _progress.progress_callable(progress, "spectrum")
        try:
            reposts = 0
            while True:
                info = self.refresh()
                if info is None:
                    reposts += 1
                    if reposts > 5:
                        raise ApiError(404, "job_lost", f"job {self.id} was lost 5 times")
                    answer = self.mesh._post_spectrum(self.request)
                    if "job" not in answer:
                        if bar:
                            bar(1.0)
                        return answer
                    self.info = answer["job"]
                    continue
                if bar:
                    bar(info["progress"])
                if info["state"] == "done":
                    _, spectrum = self.mesh.client.http.json("GET", info["result_url"])
                    return spectrum
                if info["state"] in ("failed", "cancelled"):
                    raise ApiError(422 if info["state"] == "failed" else 409,
                                   f"job_{info['state']}", info.get("message", ""))
                time.sleep(poll)
        finally:
            _progress.close(bar)

    def cancel(self):
        self.mesh.client.http.request("DELETE", self.info["url"], ok=(200, 202, 204))


class RemoteMesh:
    """A mesh stored on the server; `report` is its GET /api/meshes/{id} answer."""

    def __init__(self, client, report):
        self.client, self.report = client, report

    def __repr__(self):
        return f"RemoteMesh({self.id!r}, {self.report.get('name')!r}, {self.vertices} vertices)"

    @property
    def id(self):
        return self.report["id"]

    @property
    def name(self):
        return self.report.get("name")

    @property
    def vertices(self):
        return self.report["vertices"]

    def _path(self, rest=""):
        return f"/api/meshes/{self.id}{rest}"

    def _post_spectrum(self, request):
        _, answer = self.client.http.json("POST", self._path("/spectra"), request, ok=(200, 202))
        return answer

    def spectrum(self, k=None, laplacian=None, mass=None, wait=True, progress=True,
                 basis_precision=None):
        """Asks for the k smallest eigenpairs (defaults as the server's: k 100, cotan, voronoi).
        basis_precision "float32": a basis the server holds and stores as float32 (half the
        memory), apart from the float64 one; the filters and eigenvectors calls name it too.
        wait=True: returns the spectrum (the server's answer: eigenvalues, k, complete, ...) once
        computed, with progress as Job.wait; wait=False: the Job (or the spectrum when one is
        stored already)."""
        request = _fields.fields(laplacian=laplacian, mass=mass, k=k,
                                 basis_precision=basis_precision)
        answer = self._post_spectrum(request)
        if "job" not in answer:
            return answer
        job = Job(self, request, answer["job"])
        return job.wait(progress) if wait else job

    def _query(self, laplacian, mass, basis_precision=None):
        given = {"mass": mass, "basis_precision": basis_precision}
        query = urllib.parse.urlencode({name: value for name, value in given.items() if value})
        return f"/spectra/{laplacian or 'cotan'}" + (f"?{query}" if query else "")

    def eigenvalues(self, laplacian=None, mass=None, basis_precision=None):
        """The stored spectrum's eigenvalues (NumPy float64), those found so far while a job
        runs."""
        import numpy as np

        _, spectrum = self.client.http.json(
            "GET", self._path(self._query(laplacian, mass, basis_precision)))
        return np.asarray(spectrum["eigenvalues"], dtype=np.float64)

    def eigenvector(self, i, laplacian=None, mass=None, basis_precision=None):
        """phi_i of the stored spectrum (NumPy float32, n values)."""
        import numpy as np

        path = self._query(laplacian, mass, basis_precision)
        path = path.replace("?", f"/eigenvectors/{int(i)}?") if "?" in path else \
            f"{path}/eigenvectors/{int(i)}"
        _, _, data = self.client.http.request("GET", self._path(path),
                                              headers={"Accept": "application/octet-stream"})
        return np.frombuffer(data, dtype="<f4")

    def _positions(self, route, request):
        _, _, data = self.client.http.request(
            "POST", self._path(route), request.encode(),
            {"Accept": "application/octet-stream", "Content-Type": "application/json"})
        return _float32_rows(data)

    def filter(self, type, *, k=None, frequencies=None, gains=None, t=None, laplacian=None,
               mass=None, iterations=None, weights=None, lambda_=None, mu=None,
               basis_precision=None):
        """POST …/filter: the filtered positions (n x 3 float32, the server's answer). Spectral
        filters need the spectrum stored (spectrum() first, with the same basis_precision);
        `lambda_` is "lambda"."""
        return self._positions("/filter", _fields.fields(
            type=type, k=k, frequencies=frequencies, gains=gains, t=t, laplacian=laplacian,
            mass=mass, iterations=iterations, weights=weights, lambda_=lambda_, mu=mu,
            basis_precision=basis_precision))

    def edit(self, *, roi=None, handles=None, anchors=None, method=None, laplacian=None,
             iterations=None, axis=None, rate=None, drag=None):
        """POST …/edit: the edited positions (n x 3 float32). Fields as lapmesh.edit; `drag`
        names a drag whose frames continue from each other (ARAP)."""
        return self._positions("/edit", _fields.fields(
            method=method, laplacian=laplacian, roi=roi, anchors=anchors,
            handles=_fields.handles(handles), iterations=iterations, axis=axis, rate=rate,
            drag=drag))

    def download(self, path, format="glb"):
        """Writes the cleaned mesh to `path`: "glb", "drc.glb" (Draco-compressed GLB) or "obj"."""
        routes = {"glb": "/mesh.glb", "drc.glb": "/mesh.glb?draco=1", "obj": "/mesh.obj"}
        if format not in routes:
            raise ValueError(f"format must be one of {', '.join(routes)}; got {format!r}")
        _, _, data = self.client.http.request("GET", self._path(routes[format]))
        with open(path, "wb") as out:
            out.write(data)
        return path

    def delete(self):
        """Deletes the mesh with its spectra and cached data."""
        self.client.http.request("DELETE", self._path(), ok=(200, 204))


class Client:
    """A client for `lapmesh serve` at `url` (or a list of replicas' URLs over one data dir).
    token: the server's --token. retries: how often a refused or reset connection and a 503 that
    asks to come back are retried. Not thread-safe: one Client per thread."""

    def __init__(self, url, token=None, retries=8, timeout=300.0):
        self.http = _Http(url, token, retries, timeout)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def close(self):
        self.http.close()

    def health(self):
        return self.http.json("GET", "/api/health")[1]

    def upload(self, mesh, name=None):
        """Stores a mesh: a file path, or a pair (V, F) of arrays (sent as OBJ). Returns the
        RemoteMesh (the same one when these bytes were stored before)."""
        if isinstance(mesh, (str, os.PathLike)):
            with open(mesh, "rb") as file:
                data = file.read()
            name = name or os.path.basename(os.fspath(mesh))
        else:
            V, F = mesh
            data = _obj_bytes(V, F)
            name = name or "arrays.obj"
        query = urllib.parse.urlencode({"name": name})
        _, _, body = self.http.request("POST", f"/api/meshes?{query}", data,
                                       {"Content-Type": "application/octet-stream"},
                                       ok=(200, 201))
        return RemoteMesh(self, json.loads(body))

    def mesh(self, id):
        """The stored mesh with this id."""
        return RemoteMesh(self, self.http.json("GET", f"/api/meshes/{id}")[1])

    def meshes(self):
        """Every stored mesh, in upload order (following the listing's pages)."""
        cursor = None
        while True:
            query = urllib.parse.urlencode({"limit": 1000, **({"cursor": cursor} if cursor else {})})
            _, page = self.http.json("GET", f"/api/meshes?{query}")
            for report in page["meshes"]:
                yield RemoteMesh(self, report)
            cursor = page.get("next_cursor")
            if not cursor:
                return
