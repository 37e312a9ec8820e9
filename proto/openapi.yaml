openapi: 3.1.0
info:
  title: lapmesh HTTP API
  version: "1"
  description: |
    Upload triangle meshes, get their Laplace operators and low-frequency eigenbases, filter and
    edit them. Positions and vertex ids in every request and answer follow the cleaned mesh's
    vertex order (the upload order with unreferenced vertices dropped), as in the CLI.
    Errors are always `{"error": {"code", "message"}}`: 400 malformed request (also framing
    RFC 9112 forbids: a Content-Length that is not one decimal number or two different ones,
    Transfer-Encoding other than exactly `chunked` or beside Content-Length, whitespace before
    a header's colon, obs-fold, bare-LF lines, HTTP/1.1 without one Host; answered at once,
    after which the connection is closed), 401
    missing or wrong token, 404 unknown id or route, 405 a method the path does not have (with
    `Allow`; not listed per route below), 408 a request header not complete within 10 s or a
    request body arriving too slowly (under 16 KiB/s after 5 s), 409 state conflict, 413 too
    large (also a body sent to a route that reads none, refused unread), 422 invalid parameter,
    431 a request header over 64 KiB, 500 internal error (any operation; the message names no
    internals, the server's log has the details), 503 overloaded, 507 the server's disk or the store's index (--max-index-mb) is full.
    Messages quote what the request sent with every
    byte that is not printable UTF-8 written as `\xNN`. A smoothing or ARAP request whose
    client closes the connection before the answer stops computing; the server records it as
    499 `client_closed` (no one receives that answer).
    When the server runs with `--token`, every `/api` request needs `Authorization: Bearer <token>`
    (the scheme in any case).
    Every answer carries `Server-Timing: handler;dur=<milliseconds>`, the time spent in the server.
servers:
  - url: http://127.0.0.1:8080
security:
  - bearer: []
paths:
  /api:
    get:
      summary: The route table (every method and path this server answers).
      responses:
        "200":
          description: The routes.
          content:
            application/json:
              schema: {$ref: "#/components/schemas/RouteIndex"}
        "401": {$ref: "#/components/responses/Unauthorized"}
  /api/health:
    get:
      summary: Liveness and version; needs no token, so that load balancers and Docker healthchecks can probe a server started with --token.
      description: Answered by threads reserved for it and /metrics, so at once even while every worker thread is held by requests waiting for a slot or for their body.
      security: []
      responses:
        "200":
          description: The server is up.
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Health"}
  /api/openapi.yaml:
    get:
      summary: This document.
      responses:
        "200":
          description: OpenAPI 3.1 in YAML.
          content:
            application/yaml:
              schema: {type: string}
        "401": {$ref: "#/components/responses/Unauthorized"}
  /api/meshes:
    post:
      summary: Upload a mesh (OBJ, OFF, PLY, STL, glTF/GLB or Draco; detected from the content).
      description: |
        The body is the raw file, or a multipart form with a `file` field. The id is derived from
        the bytes (SHA-256) and, unless `weld` is `exact`, the weld, so the same upload twice gives
        the same id: `201` the first time, `200` after that. Vertices at identical positions are
        welded into one by default (every format); vertex ids everywhere are those of the welded,
        cleaned mesh.
      parameters:
        - name: name
          in: query
          description: Display name (also breaks format-detection ties by its extension).
          schema: {type: string, maxLength: 200}
        - name: weld
          in: query
          description: >-
            `exact` (default): vertices at bit-identical positions become one vertex; `off`: every
            vertex of the file stays one; a number from 0 to 0.01: vertices within that fraction of
            the bounding-box diagonal become one (transitively). Also accepted as a multipart field.
          schema:
            oneOf:
              - {type: string, enum: [exact, "off"]}
              - {type: number, minimum: 0, maximum: 0.01}
      requestBody:
        required: true
        content:
          application/octet-stream:
            schema: {type: string, format: binary}
          multipart/form-data:
            schema:
              type: object
              properties:
                file: {type: string, format: binary}
                weld: {type: string, description: "as the weld query parameter (which wins)"}
              required: [file]
      responses:
        "201":
          description: Stored.
          headers:
            Location: {schema: {type: string}}
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Mesh"}
        "200":
          description: The same bytes were stored before.
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Mesh"}
        "400": {$ref: "#/components/responses/BadRequest"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "413": {$ref: "#/components/responses/TooLarge"}
        "422": {$ref: "#/components/responses/Invalid"}
        "503": {$ref: "#/components/responses/Unavailable"}
        "507": {$ref: "#/components/responses/InsufficientStorage"}
    get:
      summary: The stored meshes, in upload order, a page at a time.
      parameters:
        - name: limit
          in: query
          description: Meshes per page.
          schema: {type: integer, minimum: 1, maximum: 1000, default: 100}
        - name: cursor
          in: query
          description: The `next_cursor` of the previous page (opaque); none for the first page.
          schema: {type: string}
      responses:
        "200":
          description: A page of meshes.
          content:
            application/json:
              schema: {$ref: "#/components/schemas/MeshList"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "422": {$ref: "#/components/responses/Invalid"}
        "503": {$ref: "#/components/responses/Unavailable"}
  /api/meshes/{id}:
    parameters:
      - $ref: "#/components/parameters/MeshId"
    get:
      summary: One mesh's report.
      responses:
        "200":
          description: The mesh.
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Mesh"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "404": {$ref: "#/components/responses/NotFound"}
        "503": {$ref: "#/components/responses/Unavailable"}
    delete:
      summary: Delete a mesh, its spectra and everything cached for it (running jobs are cancelled).
      responses:
        "204": {description: Deleted.}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "404": {$ref: "#/components/responses/NotFound"}
        "503": {$ref: "#/components/responses/Unavailable"}
  /api/meshes/{id}/mesh.glb:
    parameters:
      - $ref: "#/components/parameters/MeshId"
      - $ref: "#/components/parameters/Draco"
      - $ref: "#/components/parameters/QuantisationBits"
    get:
      summary: The cleaned mesh as binary glTF (POSITION, NORMAL, COLOR_0 when coloured, indices).
      description: >-
        For a glTF/GLB upload with materials, TEXCOORD_n or COLOR_n, the upload's own vertex layout
        (every split copy at its welded vertex's position) with its attributes, materials and images,
        and _WELDED_ID naming each vertex's welded id (VEC2 of UNSIGNED_SHORT: the id's low 16 bits,
        then its high 16 bits; 0xFFFF, 0xFFFF for none); with draco=1 that layout is
        Draco-compressed (POSITION, NORMAL, TEXCOORD_n, COLOR_n) and _WELDED_ID stays uncompressed.
      responses:
        "200":
          description: GLB.
          content:
            model/gltf-binary:
              schema: {type: string, format: binary}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "404": {$ref: "#/components/responses/NotFound"}
        "422": {$ref: "#/components/responses/Invalid"}
        "503": {$ref: "#/components/responses/Unavailable"}
  /api/meshes/{id}/mesh.obj:
    parameters:
      - $ref: "#/components/parameters/MeshId"
    get:
      summary: The cleaned mesh as Wavefront OBJ.
      description: >-
        With the upload's texture coordinates as vt where it had them: an OBJ's vt indices, or a
        glTF/GLB's TEXCOORD_0 per corner with v flipped (OBJ's v = 1 - glTF's v).
      responses:
        "200":
          description: OBJ text.
          content:
            model/obj:
              schema: {type: string}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "404": {$ref: "#/components/responses/NotFound"}
        "503": {$ref: "#/components/responses/Unavailable"}
  /api/meshes/{id}/operators/{laplacian}/laplacian.mtx:
    parameters:
      - $ref: "#/components/parameters/MeshId"
      - $ref: "#/components/parameters/Laplacian"
      - $ref: "#/components/parameters/Mass"
    get:
      summary: The Laplacian L (positive semi-definite, L = D - W) in Matrix Market format.
      responses:
        "200":
          description: Matrix Market coordinate real general, 1-based, every entry, %.17g.
          content:
            text/plain:
              schema: {type: string}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "404": {$ref: "#/components/responses/NotFound"}
        "422": {$ref: "#/components/responses/Invalid"}
        "503": {$ref: "#/components/responses/Unavailable"}
  /api/meshes/{id}/operators/{laplacian}/mass.mtx:
    parameters:
      - $ref: "#/components/parameters/MeshId"
      - $ref: "#/components/parameters/Laplacian"
      - $ref: "#/components/parameters/Mass"
    get:
      summary: The lumped mass matrix M (the identity for the graph Laplacian) in Matrix Market format.
      responses:
        "200":
          description: Matrix Market coordinate real general.
          content:
            text/plain:
              schema: {type: string}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "404": {$ref: "#/components/responses/NotFound"}
        "422": {$ref: "#/components/responses/Invalid"}
        "503": {$ref: "#/components/responses/Unavailable"}
  /api/meshes/{id}/spectra:
    parameters:
      - $ref: "#/components/parameters/MeshId"
    post:
      summary: Compute (or fetch) the k lowest eigenpairs of L phi = lambda M phi.
      description: |
        `200` with the spectrum when one with at least k pairs is already computed (a larger cached
        k serves a smaller request; the answer has the cached k), else `202` with a job. Identical
        concurrent requests share one job. Computed spectra are saved in the data dir and reloaded
        after a restart.
      requestBody:
        required: true
        content:
          application/json:
            schema: {$ref: "#/components/schemas/SpectrumRequest"}
      responses:
        "200":
          description: Already computed.
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Spectrum"}
        "202":
          description: A job computes it.
          headers:
            Location: {schema: {type: string}}
          content:
            application/json:
              schema: {$ref: "#/components/schemas/JobAccepted"}
        "400": {$ref: "#/components/responses/BadRequest"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "404": {$ref: "#/components/responses/NotFound"}
        "422": {$ref: "#/components/responses/Invalid"}
        "503": {$ref: "#/components/responses/Unavailable"}
  /api/meshes/{id}/spectra/{laplacian}:
    parameters:
      - $ref: "#/components/parameters/MeshId"
      - $ref: "#/components/parameters/Laplacian"
      - $ref: "#/components/parameters/Mass"
      - $ref: "#/components/parameters/BasisPrecision"
    get:
      summary: The computed eigenvalues, or those a running job has found so far (404 while none is).
      description: |
        Progressive: while a job computes this spectrum with the block method (every mesh over
        1,000 vertices), the pairs it has locked so far are readable here with `"complete": false`,
        `k` the pairs available and `requested_k` the job's k; they are the first pairs of the
        final answer (eigenvalues to ~1e-14 relative, the same vectors), and the eigenvector and
        filter routes use them like a complete basis of k pairs. They are refreshed as more are
        locked (at most every 0.3 s) and replaced by the complete spectrum (`"complete": true`)
        when the job is done; a failed or cancelled job leaves nothing. Smaller meshes (dense
        solve) have nothing partial. A stored complete spectrum with at least as many pairs is
        answered in preference to a partial one.
      responses:
        "200":
          description: The spectrum (complete, or the pairs locked so far).
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Spectrum"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "404": {$ref: "#/components/responses/NotFound"}
        "422": {$ref: "#/components/responses/Invalid"}
        "503": {$ref: "#/components/responses/Unavailable"}
  /api/meshes/{id}/spectra/{laplacian}/eigenvectors/{i}:
    parameters:
      - $ref: "#/components/parameters/MeshId"
      - $ref: "#/components/parameters/Laplacian"
      - $ref: "#/components/parameters/Mass"
      - $ref: "#/components/parameters/BasisPrecision"
      - $ref: "#/components/parameters/EigenIndex"
    get:
      summary: Eigenvector phi_i, one value per vertex (M-orthonormal).
      responses:
        "200":
          description: JSON by default; `Accept application/octet-stream` gives little-endian float32.
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Eigenvector"}
            application/octet-stream:
              schema: {type: string, format: binary}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "404": {$ref: "#/components/responses/NotFound"}
        "422": {$ref: "#/components/responses/Invalid"}
        "503": {$ref: "#/components/responses/Unavailable"}
  /api/meshes/{id}/spectra/{laplacian}/eigenvectors/{i}.glb:
    parameters:
      - $ref: "#/components/parameters/MeshId"
      - $ref: "#/components/parameters/Laplacian"
      - $ref: "#/components/parameters/Mass"
      - $ref: "#/components/parameters/BasisPrecision"
      - $ref: "#/components/parameters/EigenIndex"
      - $ref: "#/components/parameters/Draco"
      - $ref: "#/components/parameters/QuantisationBits"
    get:
      summary: The mesh coloured by phi_i with a diverging colour map (COLOR_0).
      responses:
        "200":
          description: GLB.
          content:
            model/gltf-binary:
              schema: {type: string, format: binary}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "404": {$ref: "#/components/responses/NotFound"}
        "422": {$ref: "#/components/responses/Invalid"}
        "503": {$ref: "#/components/responses/Unavailable"}
  /api/jobs/{id}:
    parameters:
      - name: id
        in: path
        required: true
        schema: {type: string, pattern: "^[0-9a-f]{32}$"}
    get:
      summary: A job's state and progress.
      responses:
        "200":
          description: The job.
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Job"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "404": {$ref: "#/components/responses/NotFound"}
        "503": {$ref: "#/components/responses/Unavailable"}
    delete:
      summary: Cancel a job (a queued job at once, a running one at its next progress check).
      responses:
        "200":
          description: The job after the request.
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Job"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "404": {$ref: "#/components/responses/NotFound"}
        "503": {$ref: "#/components/responses/Unavailable"}
  /api/meshes/{id}/filter:
    parameters:
      - $ref: "#/components/parameters/MeshId"
      - $ref: "#/components/parameters/Draco"
      - $ref: "#/components/parameters/QuantisationBits"
    post:
      summary: Filter the mesh's positions, the positions sent or a result held (spectral filters need a computed spectrum; 409 if absent).
      requestBody:
        required: true
        content:
          application/json:
            schema: {$ref: "#/components/schemas/FilterRequest"}
          multipart/form-data:
            schema: {$ref: "#/components/schemas/StartForm"}
      responses:
        "200": {$ref: "#/components/responses/Positions"}
        "400": {$ref: "#/components/responses/BadRequest"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "404": {$ref: "#/components/responses/NotFound"}
        "409": {$ref: "#/components/responses/Conflict"}
        "422": {$ref: "#/components/responses/Invalid"}
        "503": {$ref: "#/components/responses/Unavailable"}
  /api/meshes/{id}/roi:
    parameters:
      - $ref: "#/components/parameters/MeshId"
    post:
      summary: "The region of interest an edit with `\"roi\": {\"center\", \"radius\"}` moves."
      description: |
        The vertices whose distance from `center` along mesh edges (Dijkstra over edge lengths) is
        at most `radius`, ascending: the same set, in the same order, as an edit's
        `"answer": "roi"` rows.
      requestBody:
        required: true
        content:
          application/json:
            schema: {$ref: "#/components/schemas/RoiRequest"}
      responses:
        "200":
          description: JSON by default; `Accept application/octet-stream` gives the ids as little-endian uint32.
          headers:
            X-ROI-Count:
              description: The number of vertices in the ROI.
              schema: {type: integer}
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Roi"}
            application/octet-stream:
              schema: {type: string, format: binary, description: "uint32 little-endian vertex ids, ascending"}
        "400": {$ref: "#/components/responses/BadRequest"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "404": {$ref: "#/components/responses/NotFound"}
        "422": {$ref: "#/components/responses/Invalid"}
        "503": {$ref: "#/components/responses/Unavailable"}
  /api/meshes/{id}/edit:
    parameters:
      - $ref: "#/components/parameters/MeshId"
      - $ref: "#/components/parameters/Draco"
      - $ref: "#/components/parameters/QuantisationBits"
    post:
      summary: Laplacian or ARAP surface editing; repeated edits with the same ROI and constrained vertices reuse the factorisation.
      description: |
        With `"answer": "roi"` only the ROI's positions come back, in ascending vertex-id order (the
        order of `POST .../roi`), as JSON `{"vertices", "positions"}` or float32 rows (a GLB holds
        the whole mesh, so `"roi"` needs `Accept: application/json` or `application/octet-stream`;
        anything else is a 422). ARAP solves start from the rest state, so an answer depends on
        its request only; a request naming a `drag` continues from that drag's previous frame
        (same ROI, anchors and handle vertices), which converges further over a drag's frames.
      requestBody:
        required: true
        content:
          application/json:
            schema: {$ref: "#/components/schemas/EditRequest"}
          multipart/form-data:
            schema: {$ref: "#/components/schemas/StartForm"}
      responses:
        "200":
          description: The edited positions (cleaned vertex order), by Accept.
          headers:
            X-Factorization:
              description: "`reused` when a cached factorisation served the request, else `computed`."
              schema: {type: string, enum: [reused, computed]}
            X-ROI-Count:
              description: "The number of vertices in the edit's ROI (the rows of an `answer: roi`)."
              schema: {type: integer}
            X-Result-Id:
              description: "With `\"keep\": true`: the id of the edited positions (every vertex) the server now holds, for a later request's `base`."
              schema: {type: string, pattern: "^[0-9a-f]{32}$"}
          content:
            model/gltf-binary:
              schema: {type: string, format: binary}
            application/json:
              schema:
                oneOf:
                  - {$ref: "#/components/schemas/Positions"}
                  - {$ref: "#/components/schemas/RoiPositions"}
            application/octet-stream:
              schema: {type: string, format: binary, description: "float32 little-endian x, y, z per vertex (every vertex, or the ROI's in ascending id order), or the request's `encoding` for every vertex (AnswerEncoding)"}
        "400": {$ref: "#/components/responses/BadRequest"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "404": {$ref: "#/components/responses/NotFound"}
        "409": {$ref: "#/components/responses/Conflict"}
        "422": {$ref: "#/components/responses/Invalid"}
        "503": {$ref: "#/components/responses/Unavailable"}
  /metrics:
    get:
      summary: Prometheus text metrics (requests by route and status, latency histograms, cache bytes and hit rate, resident memory, working memory reserved by jobs and by uploads being parsed and its limit, jobs by state).
      description: Answered by the threads reserved for it and /api/health (see there).
      security: []
      responses:
        "200":
          description: Prometheus text format 0.0.4.
          content:
            text/plain:
              schema: {type: string}
  # The static files (x-static: not routes of GET /api): the page, its libraries and the samples.
  # They need no token, so that the page can load and ask for one.
  /{path}:
    get:
      summary: The web page (`--web-dir`, default the source tree's web/); `/` is index.html.
      x-static: true
      security: []
      parameters:
        - {name: path, in: path, required: true, description: "a file under the page's folder, may contain /", schema: {type: string}}
      responses:
        "200":
          description: The file.
          content:
            text/html: {schema: {type: string}}
            text/css: {schema: {type: string}}
            application/javascript: {schema: {type: string}}
        "404": {$ref: "#/components/responses/NotFound"}
  /vendor/{package}/{path}:
    get:
      summary: The page's libraries from the installed npm packages (`--vendor-dir`, default node_modules), no CDN; only these two packages.
      description: Scripts are application/javascript (module scripts need a JavaScript type), the Draco decoder application/wasm (for WebAssembly.instantiateStreaming); `Cache-Control max-age=3600`.
      x-static: true
      security: []
      parameters:
        - {name: package, in: path, required: true, schema: {type: string, enum: [three, three-mesh-bvh]}}
        - {name: path, in: path, required: true, description: "a file of the package, may contain /", schema: {type: string}}
      responses:
        "200":
          description: The file.
          content:
            application/javascript: {schema: {type: string}}
            application/wasm: {schema: {type: string, format: binary}}
        "404": {$ref: "#/components/responses/NotFound"}
  /samples/{file}:
    get:
      summary: The bundled sample meshes (`--samples-dir`, default the source tree's data/), for the page's Sample menu.
      x-static: true
      security: []
      parameters:
        - {name: file, in: path, required: true, schema: {type: string}}
      responses:
        "200":
          description: The mesh file as stored.
          content:
            text/plain: {schema: {type: string}}
            application/octet-stream: {schema: {type: string, format: binary}}
        "404": {$ref: "#/components/responses/NotFound"}
components:
  # Every error code the API answers with, its HTTP status and meaning: the one table of
  # server/api_error.h, checked against this list by tests/server/test_api_errors.cpp.
  x-error-codes:
    - {code: invalid_request, status: 400, meaning: "the request cannot be read or framed safely (httplib's own status for what it refuses itself)"}
    - {code: invalid_json, status: 400, meaning: "the body is not a JSON object"}
    - {code: invalid_mesh, status: 400, meaning: "the upload is empty or not a mesh the server reads"}
    - {code: invalid_input, status: 400, meaning: "the input is not usable as a triangle mesh"}
    - {code: unauthorized, status: 401, meaning: "the server needs Authorization: Bearer <token>"}
    - {code: not_found, status: 404, meaning: "no such mesh, job, route or eigenvector"}
    - {code: not_computed, status: 404, meaning: "the spectrum asked for is not computed yet"}
    - {code: method_not_allowed, status: 405, meaning: "the path has no such method (Allow lists its own)"}
    - {code: request_timeout, status: 408, meaning: "the request header or body arrived too slowly"}
    - {code: spectrum_required, status: 409, meaning: "a spectral filter needs a computed spectrum with enough pairs"}
    - {code: base_unavailable, status: 409, meaning: "the result named as base is no longer held: send its positions instead"}
    - {code: too_large, status: 413, meaning: "the body is over a limit, or sent to a route that reads none"}
    - {code: invalid_parameter, status: 422, meaning: "a parameter is out of its range, or the result would be"}
    - {code: solver_failed, status: 422, meaning: "a numerical method failed on this input"}
    - {code: header_too_large, status: 431, meaning: "the request header is over 64 KiB"}
    - {code: client_closed, status: 499, meaning: "the client left before its answer (recorded, never received)"}
    - {code: internal, status: 500, meaning: "an internal error (the server's log has the details)"}
    - {code: storage_error, status: 500, meaning: "the data dir cannot be read or written"}
    - {code: busy, status: 503, meaning: "no slot came free in time (with Retry-After)"}
    - {code: overloaded, status: 503, meaning: "too many jobs are queued"}
    - {code: over_time_limit, status: 503, meaning: "the request took longer than --max-request-seconds"}
    - {code: out_of_memory, status: 503, meaning: "the server ran out of memory for this request"}
    - {code: insufficient_storage, status: 507, meaning: "the data dir's disk is full, or the store's index (--max-index-mb); nothing was stored"}
  securitySchemes:
    bearer: {type: http, scheme: bearer}
  parameters:
    MeshId:
      name: id
      in: path
      required: true
      description: 32 lowercase hex digits, from POST /api/meshes.
      schema: {type: string, pattern: "^[0-9a-f]{32}$"}
    Laplacian:
      name: laplacian
      in: path
      required: true
      schema: {type: string, enum: [graph, cotan, robust]}
    Mass:
      name: mass
      in: query
      description: "Mass matrix for the cotan Laplacian (ignored for graph, whose M is the identity; for robust both names mean its one mass, the barycentric areas of its intrinsic triangulation)."
      schema: {type: string, enum: [voronoi, barycentric], default: voronoi}
    BasisPrecision:
      name: basis_precision
      in: query
      description: "Which basis: the float64 one (the default) or the float32 one computed with basis_precision float32, another spectrum."
      schema: {type: string, enum: [float64, float32], default: float64}
    EigenIndex:
      name: i
      in: path
      required: true
      description: 0-based, below the computed k.
      schema: {type: integer, minimum: 0}
    Draco:
      name: draco
      in: query
      description: 1 for KHR_draco_mesh_compression.
      schema: {type: integer, enum: [0, 1], default: 0}
    QuantisationBits:
      name: qp
      in: query
      description: Draco position quantisation bits.
      schema: {type: integer, minimum: 8, maximum: 30, default: 14}
  responses:
    Positions:
      description: The new positions (cleaned vertex order), by Accept.
      headers:
        X-Result-Id:
          description: "With `\"keep\": true`: the id of the positions the server now holds, for a later request's `base`."
          schema: {type: string, pattern: "^[0-9a-f]{32}$"}
      content:
        model/gltf-binary:
          schema: {type: string, format: binary}
        application/json:
          schema: {$ref: "#/components/schemas/Positions"}
        application/octet-stream:
          schema: {type: string, format: binary, description: "float32 little-endian x, y, z per vertex, or the request's `encoding` (AnswerEncoding)"}
    BadRequest:
      description: Malformed request (unreadable body, invalid JSON, not a mesh).
      content:
        application/json:
          schema: {$ref: "#/components/schemas/Error"}
    Unauthorized:
      description: Missing or wrong bearer token.
      content:
        application/json:
          schema: {$ref: "#/components/schemas/Error"}
    NotFound:
      description: Unknown id, nothing computed yet, or no such file.
      content:
        application/json:
          schema: {$ref: "#/components/schemas/Error"}
    Conflict:
      description: The request needs state that does not exist (yet), for example a spectrum, or a result named as `base` that is no longer held.
      content:
        application/json:
          schema: {$ref: "#/components/schemas/Error"}
    TooLarge:
      description: Over --max-upload-mb or --max-vertices, or an upload whose parse needs more working memory than --job-memory-mb.
      content:
        application/json:
          schema: {$ref: "#/components/schemas/Error"}
    Invalid:
      description: >-
        A parameter is out of range or of the wrong type, or a filter's or edit's result has a
        coordinate that is not finite or beyond ±1e15 (what an upload may hold; float32 and GLB
        hold no more): the same 422 in every answer format.
      content:
        application/json:
          schema: {$ref: "#/components/schemas/Error"}
    InsufficientStorage:
      description: The data dir's disk (or quota) is full, or an upload would take the store's index past --max-index-mb; nothing was stored and nothing is left behind.
      content:
        application/json:
          schema: {$ref: "#/components/schemas/Error"}
    Unavailable:
      description: >-
        busy: no slot came free in time (every large-body slot, for bodies over 64 KiB, stayed
        busy 10 s, or the memory such a body reserves stayed held by the bodies being received
        10 s, or every work slot 30 s: any route that computes may answer it; or, for an
        upload, the working memory its parse needs stayed reserved by jobs and other uploads
        10 s, or by other small uploads for one of at most 16 MB), with Retry-After; overloaded: too many queued jobs (--max-queued-jobs); over_time_limit: the
        request took longer than --max-request-seconds; out_of_memory. Retry later.
      headers:
        Retry-After: {description: Seconds to wait before retrying., schema: {type: integer}}
      content:
        application/json:
          schema: {$ref: "#/components/schemas/Error"}
  schemas:
    Error:
      type: object
      additionalProperties: false
      required: [error]
      properties:
        error:
          type: object
          additionalProperties: false
          required: [code, message]
          properties:
            code: {type: string, description: "stable machine-readable code, one of components.x-error-codes"}
            message: {type: string, description: "what went wrong and what to do about it"}
    RouteIndex:
      type: object
      additionalProperties: false
      required: [routes]
      properties:
        routes:
          type: array
          items:
            type: object
            additionalProperties: false
            required: [method, path]
            properties:
              method: {type: string}
              path: {type: string}
    Health:
      type: object
      additionalProperties: false
      required: [status, version]
      properties:
        status: {type: string, enum: [ok]}
        version: {type: string}
    Vector3:
      type: array
      items: {type: number}
      minItems: 3
      maxItems: 3
    Mesh:
      type: object
      additionalProperties: false
      required: [id, name, format, bytes, url, vertices, faces, components, boundary_loops,
                 non_manifold_edges, non_manifold_vertices, degenerate_faces, welded_vertices,
                 removed_unreferenced_vertices, removed_repeated_index_faces, bbox, area, warnings,
                 weld]
      properties:
        id: {type: string, pattern: "^[0-9a-f]{32}$"}
        name: {type: string}
        format: {type: string, enum: [obj, off, ply, stl, gltf, glb, drc]}
        bytes: {type: integer, description: size of the uploaded file}
        url: {type: string}
        weld: {type: string, description: "how it was welded: exact, off or the tolerance"}
        vertices: {type: integer}
        faces: {type: integer}
        components: {type: integer}
        boundary_loops: {type: integer}
        non_manifold_edges: {type: integer}
        non_manifold_vertices: {type: integer}
        degenerate_faces: {type: integer}
        negative_cotan_weights: {type: integer, description: "edges whose cotangent weight is negative (obtuse angles opposite); when non-zero the robust Laplacian is worth choosing. Absent in reports stored by earlier versions"}
        welded_vertices: {type: integer, description: "vertices of the file merged into another at (nearly) its position"}
        removed_unreferenced_vertices: {type: integer}
        removed_repeated_index_faces: {type: integer, description: "faces with a repeated vertex id, also those made so by welding"}
        bbox:
          type: object
          additionalProperties: false
          required: [min, max]
          properties:
            min: {$ref: "#/components/schemas/Vector3"}
            max: {$ref: "#/components/schemas/Vector3"}
        area: {type: number}
        warnings: {type: array, items: {type: string}}
    MeshList:
      type: object
      additionalProperties: false
      required: [meshes, next_cursor]
      properties:
        meshes:
          type: array
          maxItems: 1000
          items: {$ref: "#/components/schemas/Mesh"}
        next_cursor:
          type: [string, "null"]
          description: Pass as `cursor` for the next page; null on the last page.
    SpectrumRequest:
      type: object
      additionalProperties: false
      properties:
        laplacian: {type: string, enum: [graph, cotan, robust], default: cotan, description: "robust: the cotangent Laplacian of the intrinsic Delaunay triangulation of the tufted cover (Sharp and Crane 2020), for non-manifold, degenerate and obtuse triangles"}
        mass: {type: string, enum: [voronoi, barycentric], default: voronoi, description: "ignored for graph; for robust either name is its barycentric intrinsic mass, answered as barycentric"}
        k: {type: integer, minimum: 1, default: 100, description: "at most the eigenpairs the mesh can have (vertices - 1 up to 1,000 vertices, vertices / 2 above) and --max-k"}
        basis_precision: {type: string, enum: [float64, float32], default: float64, description: "how the server holds and stores the eigenvectors: float32 is half the memory and disk, each entry rounded to nearest, solved in doubles as float64 is (eigenvalues unchanged); a spectrum apart from the float64 one, with its own job, cache entry and basis file; the error it costs filters is in docs/eigenbasis.md"}
    Spectrum:
      type: object
      additionalProperties: false
      required: [laplacian, mass, basis_precision, k, eigenvalues, computed_seconds, complete, requested_k, persisted]
      properties:
        laplacian: {type: string, enum: [graph, cotan, robust]}
        mass: {type: string, enum: [voronoi, barycentric, none]}
        basis_precision: {type: string, enum: [float64, float32]}
        k: {type: integer, description: "the eigenpairs available now; when complete, more than requested_k if k cut a cluster of equal eigenvalues (returned whole)"}
        eigenvalues: {type: array, items: {type: number}, description: ascending}
        computed_seconds: {type: number, description: "the job's run time; for a partial spectrum, its time so far"}
        complete: {type: boolean, description: "false for the pairs a running job has locked so far"}
        requested_k: {type: integer, description: "the k asked for: the running job's (partial), or the one the basis was computed for"}
        persisted: {type: boolean, description: "false for a partial spectrum, and for one whose basis file could not be written (a full disk): served from memory until evicted or restart"}
    Eigenvector:
      type: object
      additionalProperties: false
      required: [values]
      properties:
        values: {type: array, items: {type: number}}
    Job:
      type: object
      additionalProperties: false
      required: [id, state, progress, pairs, message, result_url, url]
      properties:
        id: {type: string}
        state: {type: string, enum: [queued, running, done, failed, cancelled]}
        progress: {type: number, minimum: 0, maximum: 1}
        pairs: {type: integer, minimum: 0, description: "eigenpairs readable at result_url now: those locked so far while it runs (block method), k once done, 0 if it failed or was cancelled"}
        message: {type: string, description: "why it waits, failed or was cancelled, or a note on its result: e.g. \"waiting for job memory (--job-memory-mb)\" while queued, \"the mesh … was deleted while the job ran; nothing was stored\" when another server on the data dir deleted its mesh (failed)"}
        result_url: {type: string, description: where the result is once the job is done}
        url: {type: string}
    JobAccepted:
      type: object
      additionalProperties: false
      required: [job]
      properties:
        job: {$ref: "#/components/schemas/Job"}
    Positions:
      type: object
      additionalProperties: false
      required: [positions]
      properties:
        positions:
          type: array
          items: {$ref: "#/components/schemas/Vector3"}
    RoiPositions:
      type: object
      additionalProperties: false
      required: [vertices, positions]
      properties:
        vertices: {type: array, items: {type: integer, minimum: 0}, description: "the ROI, ascending ids"}
        positions:
          type: array
          items: {$ref: "#/components/schemas/Vector3"}
          description: one row per entry of vertices
    RoiRequest:
      type: object
      additionalProperties: false
      required: [center, radius]
      properties:
        center: {type: integer, minimum: 0, description: a vertex id}
        radius: {type: number, minimum: 0, description: "distance along edges, in the mesh's units"}
    Roi:
      type: object
      additionalProperties: false
      required: [vertices, count]
      properties:
        vertices: {type: array, items: {type: integer, minimum: 0}, description: ascending ids}
        count: {type: integer}
    FilterRequest:
      description: >-
        One filter: `type` and that type's fields, nothing else (any other field is a 422). The
        spectral filters run on the stored spectrum that `laplacian` and `mass` name (409 if it is
        not computed, or has fewer pairs than the filter reads); the classical smoothing filters
        need no spectrum. `positions` (or a form's `positions` part) is the shape to filter instead
        of the stored mesh's: the spectral filters project it onto the stored basis (the stored
        mesh's mass), smoothing runs on the mesh with those positions. `lapmesh filter --type TYPE`
        takes the same fields under the same names, defaults and ranges (`--k 30`; the CLI filters
        the mesh file it is given, so it has no `positions`).
      oneOf:
        - type: object
          additionalProperties: false
          required: [type, k]
          properties:
            type: {type: string, enum: [lowpass]}
            positions: {$ref: "#/components/schemas/StartPositions"}
            base: {$ref: "#/components/schemas/StartBase"}
            keep: {$ref: "#/components/schemas/KeepResult"}
            encoding: {$ref: "#/components/schemas/AnswerEncoding"}
            laplacian: {type: string, enum: [graph, cotan, robust], default: cotan}
            mass: {type: string, enum: [voronoi, barycentric], default: voronoi}
            basis_precision: {type: string, enum: [float64, float32], default: float64, description: "the spectrum filtered with: the float32 one must be computed with the same basis_precision"}
            k: {type: integer, minimum: 1, description: "keep the k lowest frequencies (409 when the spectrum has fewer pairs)"}
        - type: object
          additionalProperties: false
          required: [type, frequencies]
          properties:
            type: {type: string, enum: [bandreject]}
            positions: {$ref: "#/components/schemas/StartPositions"}
            base: {$ref: "#/components/schemas/StartBase"}
            keep: {$ref: "#/components/schemas/KeepResult"}
            encoding: {$ref: "#/components/schemas/AnswerEncoding"}
            laplacian: {type: string, enum: [graph, cotan, robust], default: cotan}
            mass: {type: string, enum: [voronoi, barycentric], default: voronoi}
            basis_precision: {type: string, enum: [float64, float32], default: float64, description: "the spectrum filtered with: the float32 one must be computed with the same basis_precision"}
            frequencies: {type: array, items: {type: integer, minimum: 0}, description: "eigenvalue indices removed, each below the spectrum's k (409 otherwise); at most the largest k the mesh may have (see the spectra request) of them"}
        - type: object
          additionalProperties: false
          required: [type, gains]
          properties:
            type: {type: string, enum: [transfer]}
            positions: {$ref: "#/components/schemas/StartPositions"}
            base: {$ref: "#/components/schemas/StartBase"}
            keep: {$ref: "#/components/schemas/KeepResult"}
            encoding: {$ref: "#/components/schemas/AnswerEncoding"}
            laplacian: {type: string, enum: [graph, cotan, robust], default: cotan}
            mass: {type: string, enum: [voronoi, barycentric], default: voronoi}
            basis_precision: {type: string, enum: [float64, float32], default: float64, description: "the spectrum filtered with: the float32 one must be computed with the same basis_precision"}
            gains: {type: array, items: {type: number}, description: "gain per eigenvalue index; missing = 1; at most the spectrum's k of them (409 beyond)"}
        - type: object
          additionalProperties: false
          required: [type, t]
          properties:
            type: {type: string, enum: [heat]}
            positions: {$ref: "#/components/schemas/StartPositions"}
            base: {$ref: "#/components/schemas/StartBase"}
            keep: {$ref: "#/components/schemas/KeepResult"}
            encoding: {$ref: "#/components/schemas/AnswerEncoding"}
            laplacian: {type: string, enum: [graph, cotan, robust], default: cotan}
            mass: {type: string, enum: [voronoi, barycentric], default: voronoi}
            basis_precision: {type: string, enum: [float64, float32], default: float64, description: "the spectrum filtered with: the float32 one must be computed with the same basis_precision"}
            t: {type: number, minimum: 0, description: "diffusion time: gains e^(-t λ_i)"}
        - type: object
          additionalProperties: false
          required: [type]
          description: "x ← x − λ D⁻¹ L x per iteration"
          properties:
            type: {type: string, enum: [laplacian_explicit]}
            positions: {$ref: "#/components/schemas/StartPositions"}
            base: {$ref: "#/components/schemas/StartBase"}
            keep: {$ref: "#/components/schemas/KeepResult"}
            encoding: {$ref: "#/components/schemas/AnswerEncoding"}
            weights: {type: string, enum: [uniform, cotan, robust], default: uniform, description: "the graph, the cotangent or the robust Laplacian"}
            iterations: {type: integer, minimum: 1, maximum: 10000, default: 10}
            lambda: {type: number, exclusiveMinimum: 0, maximum: 1, default: 0.5}
        - type: object
          additionalProperties: false
          required: [type]
          description: "(M + t L) x' = M x per iteration; M = I for uniform weights, the lumped mass for cotan, the robust Laplacian's own for robust"
          properties:
            type: {type: string, enum: [laplacian_implicit]}
            positions: {$ref: "#/components/schemas/StartPositions"}
            base: {$ref: "#/components/schemas/StartBase"}
            keep: {$ref: "#/components/schemas/KeepResult"}
            encoding: {$ref: "#/components/schemas/AnswerEncoding"}
            weights: {type: string, enum: [uniform, cotan, robust], default: uniform, description: "the graph, the cotangent or the robust Laplacian"}
            iterations: {type: integer, minimum: 1, maximum: 10000, default: 10}
            t: {type: number, minimum: 0, description: "time step; default 1 for uniform weights (dimensionless), 0.001 × surface area for cotan (an area)"}
            mass: {type: string, enum: [voronoi, barycentric], default: voronoi, description: "M for cotan weights (robust weights have their one mass)"}
        - type: object
          additionalProperties: false
          required: [type]
          description: "a λ step then a μ step per iteration"
          properties:
            type: {type: string, enum: [taubin]}
            positions: {$ref: "#/components/schemas/StartPositions"}
            base: {$ref: "#/components/schemas/StartBase"}
            keep: {$ref: "#/components/schemas/KeepResult"}
            encoding: {$ref: "#/components/schemas/AnswerEncoding"}
            weights: {type: string, enum: [uniform, cotan, robust], default: uniform, description: "the graph, the cotangent or the robust Laplacian"}
            iterations: {type: integer, minimum: 1, maximum: 10000, default: 10}
            lambda: {type: number, exclusiveMinimum: 0, maximum: 1, default: 0.5}
            mu: {type: number, minimum: -1, default: -0.53, description: "−1 ≤ μ < −λ"}
    StartPositions:
      description: >-
        The shape a filter or an edit starts from instead of the stored mesh's positions (a result
        shown before, so that operations build on each other): x, y, z of each vertex in the
        cleaned vertex order, exactly 3 × vertices numbers, each finite with |x| ≤ 1e15 (a 422
        naming the field otherwise; a longer list is refused by its length). As float32, send a
        `multipart/form-data` body instead (StartForm).
      type: array
      items: {type: number}
    StartBase:
      description: >-
        A result the server holds, named instead of sending its positions: the `X-Result-Id` of an
        answer to a request of this mesh with `"keep": true`. The same start, bit for bit, as those
        positions sent as float32 (the edit's factorisation is shared with them too). Malformed, or
        given with `positions` (or a form's `positions` part), a 422; no longer held (held results
        are evicted as the cache fills, and go with their mesh), a 409 `base_unavailable`: send the
        positions instead.
      type: string
      pattern: "^[0-9a-f]{32}$"
    KeepResult:
      description: >-
        true: the server holds the answer's positions (every vertex, also under `"answer": "roi"`),
        charged to its cache like any cached value, and names them in the answer's `X-Result-Id`
        for a later request's `base`; the positions answered and held are rounded to float32 (as
        the float32 and GLB answers carry them).
      type: boolean
      default: false
    AnswerEncoding:
      description: >-
        How a whole-mesh `application/octet-stream` answer carries the positions (JSON and GLB
        answers, and `"answer": "roi"`, carry float32 only: a 422 otherwise). `float32`: x, y, z
        per vertex as float32. `quantized` (half the bytes): six little-endian float64, the
        bounding box's minimum x, y, z and the quantisation step per axis (extent / 65535; 0 for a
        flat axis), then per vertex three uint16 q, each coordinate = minimum + q × step, rounded
        to the nearest step (within half a step of the float32 answer). `quantized_normals`: those,
        then per vertex two int8, its area-weighted unit normal's octahedral map (x, y) × 127
        (within about a degree), so that a display needs no normals pass. The result held by
        `keep` is the float32 one whatever the encoding. Another value is a 422.
      type: string
      enum: [float32, quantized, quantized_normals]
      default: float32
    StartForm:
      description: >-
        A filter or edit request with float32 start positions: the part `request` holds the JSON
        fields (without `positions`), the part `positions` little-endian float32 x, y, z per vertex
        (12 bytes each). Any other part, a part given twice or no `request` is a 400; positions
        also in `request`, a wrong length or a non-finite value a 422.
      type: object
      required: [request]
      properties:
        request: {type: string, description: "the JSON request (FilterRequest or EditRequest)"}
        positions: {type: string, format: binary}
    EditRequest:
      description: >-
        Each method takes its own fields only (any other is a 422): laplacian `roi`, `anchors`,
        `handles`; arap those and `iterations`; stretch `axis` and `rate`; every method `laplacian`,
        `answer` and `drag`. `lapmesh edit` takes the same fields under the same names
        (`--roi I,J,...|@FILE`, `--roi-center`, `--roi-radius`, `--anchors`, one `--handle V:X,Y,Z`
        per handle, `V:X,Y,Z:R` with a region; `answer`, `drag` and `positions` are HTTP only). With `positions` (or a form's
        `positions` part) the edit is of the mesh with those positions: its rest shape, operators
        and stretch extents; an ROI ball is measured along the stored mesh's edges, as
        `POST .../roi` measures it.
      type: object
      additionalProperties: false
      properties:
        method: {type: string, enum: [laplacian, arap, stretch], default: laplacian}
        laplacian: {type: string, enum: [graph, cotan, robust], default: cotan, description: "laplacian and stretch (arap uses cotangent weights: graph and robust are a 422)"}
        roi:
          oneOf:
            - type: array
              items: {type: integer, minimum: 0}
            - type: object
              additionalProperties: false
              required: [center, radius]
              properties:
                center: {type: integer, minimum: 0}
                radius: {type: number, minimum: 0}
        anchors: {type: array, items: {type: integer, minimum: 0}, description: "at most vertices ids"}
        handles:
          type: array
          items:
            type: object
            additionalProperties: false
            required: [vertex, position]
            properties:
              vertex: {type: integer, minimum: 0}
              position: {$ref: "#/components/schemas/Vector3"}
              region: {type: number, minimum: 0, default: 0, description: "the radius (along the stored mesh's edges, as an ROI ball's) of the vertices that move with this handle as one piece, each by the handle's displacement from the start shape: the ball's vertices that are neither anchors nor handles nor in an earlier handle's region, in ascending id order after the handle; the same as listing each as a handle. 0: the handle alone"}
        iterations: {type: integer, minimum: 1, default: 100, description: "arap only: most local/global iterations per request (it stops earlier once converged); a drag frame should ask for a few"}
        answer: {type: string, enum: [all, roi], default: all, description: "roi: only the ROI's rows (JSON or float32 answers only)"}
        positions: {$ref: "#/components/schemas/StartPositions"}
        base: {$ref: "#/components/schemas/StartBase"}
        keep: {$ref: "#/components/schemas/KeepResult"}
        encoding: {$ref: "#/components/schemas/AnswerEncoding"}
        drag: {type: string, minLength: 1, maxLength: 64, pattern: "^[ -~]+$", description: "arap: a client's name for one drag; frames with the same drag and the same ROI, anchors and handle vertices continue from the previous frame instead of the rest state (ignored by the other methods)"}
        axis: {type: string, enum: [x, y, z], default: y, description: "stretch only"}
        rate: {type: number, default: 0.3, description: "stretch only: the highest vertex moves by rate × the extent along the axis"}
