# The contract of litblitd's HTTP API, version 1, in OpenAPI 3.1.
#
# This file is the source: the build turns it into JSON (scripts/openapi2c.py,
# PyYAML) that litblitd compiles in and serves at GET /api/v1/openapi.json.
# doc/api.md is the prose reference; tests/integration/test_openapi.py checks
# the daemon's real answers against this document. Keep all three in step.
#
# YAML notes: quote what YAML 1.1 would read as something else (status codes,
# times, "on"/"off"/"yes"/"no"); the build refuses keys that are not strings.
#
# Generated types (tests/types): a `$ref` never has siblings. Write one with a
# description, `required`, `properties` or any other keyword beside it as
# `allOf: [{$ref: ...}]` plus those keywords: JSON Schema 2020-12 reads both
# alike, but generators such as openapi-typescript read a `$ref` alone and
# drop its siblings (and with them `required`). A schema that makes more of
# another's fields required (JobSpec) says so with allOf too, at each level.
openapi: 3.1.0
info:
  title: litblitd
  # the build writes the package version here (PACKAGE_VERSION); a daemon
  # with server_tokens = off serves "0" instead, which hides its version
  version: 0.1.0
  summary: The litblit render service
  description: |
    litblitd renders litblit jobs over HTTP. Upload an exemplar and normal
    maps once as content-addressed *assets*, submit a *job* (the job document
    `litblit render` reads, with asset ids where the CLI takes file paths),
    follow its progress as Server-Sent Events, and fetch the frames one by
    one or as a zip. doc/api.md is the prose reference; litblitd(8)
    describes the daemon, litblit(1) the job document.

    **Errors.** Every 4xx and 5xx answer is JSON (`Error`):
    `{"error": {"code", "message", "field"?}}`. `code` is stable and meant
    for programs (one of `ErrorCode`), `message` is for people, `field` names
    the job field or request parameter at fault when there is one.

    **Authentication.** When the daemon has bearer tokens (`tokens_file`),
    every operation here that does not say `security: []` needs
    `Authorization: Bearer <token>`; missing or wrong is `401 unauthorized`,
    answered before routing (so a path under /api/ without a token is 401,
    never 404 or 405). Ten wrong tokens from one network (its /24 or /64)
    within a minute block it for `Retry-After` seconds: tokens from it that
    cannot be right get `429 too_many_failures` without being compared; a
    right token is always served.

    **Ownership.** With tokens, jobs and assets belong to the token that
    made them (an asset: the tokens that uploaded its bytes, or own a job
    that uses it). Another token's job or asset is answered exactly as one
    that does not exist (`404 no_such_job`, `404 no_such_asset`, `422
    unknown_asset`), and the job list shows one's own jobs. An admin token
    (`admin TOKEN` in the tokens file) sees everything.
    A daemon without tokens serves every operation without one and ignores
    the header; `GET /api/v1/info` says which (`auth`).

    **Answers every operation may give**, besides those it lists: `421
    misdirected_request` when the `Host` header names a host the daemon does
    not answer to (a guard against DNS rebinding); `413 too_large` for a body
    on an operation that takes none (over 64 KiB) or a body over
    `max_upload_bytes`; `503 out_of_memory` with `Retry-After`.

    **Routing.** An unknown path is `404 not_found`; a known path with
    another method is `405 method_not_allowed` with an `Allow` header that
    lists the methods of that path here (`HEAD` wherever `GET` is). `HEAD`
    is answered wherever `GET` is, with the same headers and no body.

    **Cross-origin requests.** A `POST` or `DELETE` whose `Origin` is not
    this daemon's, or with `Sec-Fetch-Site: cross-site`, is `403
    cross_origin` unless `cors_origins` lists the origin. A listed origin's
    requests carry `Access-Control-Allow-Origin`, `Vary: Origin` and
    `Access-Control-Expose-Headers`; its preflights (`OPTIONS` with `Origin`
    and `Access-Control-Request-Method`, on any path) get `204` with
    `Access-Control-Allow-Methods`, `-Allow-Headers` and `-Max-Age`;
    another origin's preflight gets `403 cross_origin`.

    **Caching.** JSON answers are `Cache-Control: no-store`. Assets and
    frames never change once they exist: strong `ETag`, `immutable`, and
    `If-None-Match` gives `304`. The form's files and this document are
    `no-cache` with an `ETag` (revalidate, `304` when unchanged).
tags:
  - name: assets
    description: content-addressed images (PNG, OpenEXR), uploaded once
  - name: jobs
    description: submit, list, inspect, cancel and delete render jobs
  - name: frames
    description: the rendered frames, one by one or as a zip
  - name: operations
    description: probes, metrics, the service description and this document
  - name: form
    description: the browser form's static files
security:
  - bearerAuth: []

paths:
  /api/v1/assets:
    post:
      tags: [assets]
      operationId: uploadAsset
      summary: Upload a PNG or OpenEXR image
      description: |
        Stored under the SHA-256 of its bytes: uploading the same file again
        costs nothing and returns the same id. The header is checked against
        `max_pixels` before anything is stored or allocated, then the whole
        image is decoded once so truncated or corrupt data is refused. The
        decode runs on the daemon's verification pool (`verify_threads`),
        not on an HTTP thread, under a deadline (`verify_timeout`); the
        request waits meanwhile. Bytes stored already (the same SHA-256)
        are answered at once from their header, without decoding again.
        `application/octet-stream` leaves the format to the magic number; a
        body of the other format than its `image/*` type says is refused.
        `purpose=normals` says the file is a normal map: an OpenEXR file
        must then hold a layer the normal reader picks (`layer`, as a job's
        `guide.layer` names it, or by default `*.Normal`, `Normal`, `N`,
        then `R,G,B`), else 422 `no_normal_layer` naming the layers it has.
      parameters:
        - name: purpose
          in: query
          description: |
            what the file is for: `normals` (a normal map; see above) or
            `any` (default: any use, no layer checked)
          schema:
            type: string
            enum: [normals, any]
        - name: layer
          in: query
          description: with `purpose=normals`, the EXR layer a job's `guide.layer` will name
          schema:
            type: string
            maxLength: 127
      requestBody:
        required: true
        content:
          image/png:
            schema:
              type: string
              contentMediaType: image/png
          image/x-exr:
            schema:
              type: string
              contentMediaType: image/x-exr
          application/octet-stream:
            schema:
              type: string
              contentMediaType: application/octet-stream
      responses:
        '200':
          description: already stored (the same bytes were uploaded before)
          headers:
            Location:
              $ref: '#/components/headers/AssetLocation'
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Asset'
        '201':
          description: stored
          headers:
            Location:
              $ref: '#/components/headers/AssetLocation'
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Asset'
        '400':
          description: |
            `bad_parameter` (field `purpose` or `layer`): not one of the
            values above; `bad_png`: not a PNG or OpenEXR file, a PNG that is truncated,
            corrupt or unsupported, with data after IEND or over 1 MiB of
            ancillary chunks, or an EXR sent as `image/png`; `bad_exr`: an
            OpenEXR file that is truncated, corrupt, deep or DWA-compressed,
            or a PNG sent as `image/x-exr`
          content:
            application/json:
              schema:
                allOf:
                  - $ref: '#/components/schemas/Error'
                properties:
                  error:
                    properties:
                      code:
                        enum: [bad_parameter, bad_png, bad_exr]
        '401':
          $ref: '#/components/responses/Unauthorized'
        '403':
          $ref: '#/components/responses/CrossOrigin'
        '413':
          description: |
            `too_many_pixels`: width × height over `max_pixels` (the message
            gives both); `exr_too_large`: an EXR over a limit of its own (a
            chunk over 64 MiB decoded, a tile over 4096 a side, over 1024
            channels a part, over `max_pixels` × 64 samples; the message
            names it); `too_large`: the body is over `max_upload_bytes`;
            `verify_timeout`: its chunks did not decode within
            `verify_timeout` seconds (the message gives it)
          content:
            application/json:
              schema:
                allOf:
                  - $ref: '#/components/schemas/Error'
                properties:
                  error:
                    properties:
                      code:
                        enum: [too_many_pixels, exr_too_large, too_large, verify_timeout]
        '415':
          $ref: '#/components/responses/UnsupportedMediaType'
        '421':
          $ref: '#/components/responses/Misdirected'
        '422':
          description: |
            `no_normal_layer` (field `purpose`): `purpose=normals`, and the
            EXR has no layer the normal reader picks (or not `layer`); the
            message lists the layers it has
          content:
            application/json:
              schema:
                allOf:
                  - $ref: '#/components/schemas/Error'
                properties:
                  error:
                    properties:
                      code:
                        const: no_normal_layer
        '429':
          $ref: '#/components/responses/TooManyUploads'
        '500':
          $ref: '#/components/responses/Internal'
        '503':
          $ref: '#/components/responses/UploadUnavailable'
        '507':
          $ref: '#/components/responses/InsufficientStorage'

  /api/v1/assets/{id}:
    parameters:
      - $ref: '#/components/parameters/AssetId'
    get:
      tags: [assets]
      operationId: getAsset
      summary: Download an asset, or (HEAD) check that it exists
      parameters:
        - $ref: '#/components/parameters/IfNoneMatch'
      responses:
        '200':
          description: the asset's bytes, as uploaded
          headers:
            ETag:
              required: true
              description: '`"<id>"`: the id is the hash of the bytes'
              schema:
                type: string
                pattern: '^"sha256:[0-9a-f]{64}"$'
            Cache-Control:
              required: true
              description: |
                `public, max-age=31536000, immutable`; `private, ...` when the
                daemon has tokens
              schema:
                type: string
                enum:
                  - public, max-age=31536000, immutable
                  - private, max-age=31536000, immutable
          content:
            image/png:
              schema:
                type: string
                contentMediaType: image/png
            image/x-exr:
              schema:
                type: string
                contentMediaType: image/x-exr
        '304':
          $ref: '#/components/responses/NotModified'
        '401':
          $ref: '#/components/responses/Unauthorized'
        '404':
          description: '`no_such_asset`: no such asset, not an asset id, or another token''s asset'
          content:
            application/json:
              schema:
                allOf:
                  - $ref: '#/components/schemas/Error'
                properties:
                  error:
                    properties:
                      code:
                        const: no_such_asset
        '421':
          $ref: '#/components/responses/Misdirected'
        '429':
          $ref: '#/components/responses/TooManyFailures'
        '500':
          $ref: '#/components/responses/Internal'
        '503':
          $ref: '#/components/responses/Unavailable'

  /api/v1/assets/{id}/coverage.png:
    parameters:
      - $ref: '#/components/parameters/AssetId'
    get:
      tags: [assets]
      operationId: getAssetCoverage
      summary: What an exemplar's normal map shows, drawn on a lit sphere
      description: |
        The asset decoded as a job's `exemplar_normals` (the exemplar's own
        normal map) is decoded, by the `exemplar_guide` conventions the
        query names (the values of those job keys; the defaults otherwise),
        and drawn on a sphere of 128 × 128 pixels: each normal the map
        shows opaque white, the others faint gray and transparent. The
        browser form shows it beside its "Exemplar normal map" input. The
        decode runs on the verification pool (`verify_threads`), not on an
        HTTP thread. The picture depends on the asset, the conventions and
        the daemon's version only: the entity tag names them, and the
        asset's caching rules apply.
      parameters:
        - $ref: '#/components/parameters/IfNoneMatch'
        - name: space
          in: query
          description: '`exemplar_guide.space`: `view` (world needs a camera, which a query cannot give)'
          schema:
            type: string
            enum: [view, world]
        - name: y
          in: query
          description: '`exemplar_guide.y`'
          schema:
            type: string
            enum: [up, down]
        - name: z
          in: query
          description: '`exemplar_guide.z`'
          schema:
            type: string
            enum: [toward, away]
        - name: encoding
          in: query
          description: '`exemplar_guide.encoding`'
          schema:
            type: string
            enum: [auto, packed, signed]
        - name: alpha
          in: query
          description: '`exemplar_guide.alpha`'
          schema:
            type: string
            enum: [auto, straight, premultiplied]
        - name: layer
          in: query
          description: '`exemplar_guide.layer`: the EXR layer of the normals'
          schema:
            type: string
            maxLength: 127
      responses:
        '200':
          description: the sphere, 128 × 128, 8-bit RGBA
          headers:
            ETag:
              required: true
              description: the asset, the conventions and the daemon's version
              schema:
                type: string
                pattern: '^"coverage-[0-9a-f]{16}"$'
            Cache-Control:
              required: true
              description: as `GET /api/v1/assets/{id}` answers it
              schema:
                type: string
                enum:
                  - public, max-age=31536000, immutable
                  - private, max-age=31536000, immutable
          content:
            image/png:
              schema:
                type: string
                contentMediaType: image/png
        '304':
          $ref: '#/components/responses/NotModified'
        '400':
          description: |
            `bad_parameter` (field: the query parameter): not one of its
            values (the message names the `exemplar_guide` key and its
            values), or `space=world`, which needs a camera
          content:
            application/json:
              schema:
                allOf:
                  - $ref: '#/components/schemas/Error'
                properties:
                  error:
                    properties:
                      code:
                        const: bad_parameter
        '401':
          $ref: '#/components/responses/Unauthorized'
        '404':
          description: '`no_such_asset`: no such asset, not an asset id, or another token''s asset'
          content:
            application/json:
              schema:
                allOf:
                  - $ref: '#/components/schemas/Error'
                properties:
                  error:
                    properties:
                      code:
                        const: no_such_asset
        '413':
          description: '`too_many_pixels`: the asset is over today''s `max_pixels`'
          content:
            application/json:
              schema:
                allOf:
                  - $ref: '#/components/schemas/Error'
                properties:
                  error:
                    properties:
                      code:
                        const: too_many_pixels
        '421':
          $ref: '#/components/responses/Misdirected'
        '422':
          description: |
            `not_normal_map` (field `exemplar_normals`): the asset is no
            normal map litblit reads that way (a gray PNG, an EXR without
            the layer, or a picture most of whose covered pixels are no
            unit normals, such as the painting itself); the message says
            which
          content:
            application/json:
              schema:
                allOf:
                  - $ref: '#/components/schemas/Error'
                properties:
                  error:
                    properties:
                      code:
                        const: not_normal_map
        '429':
          $ref: '#/components/responses/TooManyUploads'
        '500':
          $ref: '#/components/responses/Internal'
        '503':
          $ref: '#/components/responses/UploadUnavailable'

  /api/v1/jobs:
    post:
      tags: [jobs]
      operationId: submitJob
      summary: Submit a job (JSON with asset ids, or multipart with the files)
      description: |
        `application/json`: a job document whose `exemplar` and `normals`
        (and `exemplar_normals`, the exemplar's own normal map, when it has
        one) are ids of stored assets.

        `multipart/form-data` (what the browser form sends): a `job` part
        with the job document and the images as parts. Each image part is
        checked exactly as `POST /api/v1/assets` checks an upload (on the
        verification pool, the `normal` parts as with `purpose=normals` and
        the job's `guide.layer`) and stored as an asset once the job is
        accepted (nothing is stored for a job that is refused). An absent `exemplar` takes the uploaded exemplar;
        an absent `exemplar_normals` the `exemplar_normals` part (checked
        as a normal map, with the job's `exemplar_guide.layer`, and of the
        exemplar's size); an absent `normals` takes the uploaded normal maps in part order (one
        map: a rotation job; several: a sequence, one per frame); a reference
        equal to an uploaded part's file name is replaced by that part's
        asset id; any other reference must be an asset id. `position` parts
        become `guide.position` the same way. Other part names are refused.

        With an `Idempotency-Key` (the IETF httpapi draft), a retry after a
        timeout does not make a second job: the same key and body within
        24 hours (per client, kept across restarts) answer `202` with the
        first job (`Idempotent-Replayed: true`).
      parameters:
        - name: Idempotency-Key
          in: header
          description: |
            1..255 printable ASCII characters, bare or as a quoted string
            (`"8e03978e-40d5-43e8-bc93-6894a57f9324"`); a malformed key is
            400 `bad_request` (field `Idempotency-Key`)
          schema:
            type: string
      requestBody:
        required: true
        content:
          application/json:
            schema:
              allOf:
                - $ref: '#/components/schemas/JobDocument'
              required: [exemplar, normals]
          multipart/form-data:
            schema:
              type: object
              required: [job]
              additionalProperties: false
              properties:
                job:
                  $ref: '#/components/schemas/JobDocument'
                exemplar:
                  description: the exemplar, a PNG (optional when the job names an asset id)
                  type: string
                  contentMediaType: application/octet-stream
                exemplar_normals:
                  description: the exemplar's own normal map, PNG or OpenEXR, of the exemplar's size (it becomes exemplar_normals)
                  type: string
                  contentMediaType: application/octet-stream
                normal:
                  description: normal maps, PNG or OpenEXR, one part each, in frame order
                  type: array
                  items:
                    type: string
                    contentMediaType: application/octet-stream
                position:
                  description: position passes, one per normal map (they become guide.position)
                  type: array
                  items:
                    type: string
                    contentMediaType: application/octet-stream
            encoding:
              job:
                contentType: application/json
              exemplar:
                contentType: image/png, image/x-exr, application/octet-stream
              exemplar_normals:
                contentType: image/png, image/x-exr, application/octet-stream
              normal:
                contentType: image/png, image/x-exr, application/octet-stream
              position:
                contentType: image/png, image/x-exr, application/octet-stream
      responses:
        '202':
          description: accepted; the job's status document (a replayed key's job as it is now)
          headers:
            Location:
              $ref: '#/components/headers/JobLocation'
            Idempotent-Replayed:
              description: '`true` when an Idempotency-Key named a job made before'
              schema:
                type: string
                const: 'true'
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Job'
        '400':
          description: |
            `bad_json`: the job document is not JSON or empty;
            `bad_multipart` (field `job`, `exemplar` or `exemplar_normals`):
            no `job` part, two `job`, `exemplar` or `exemplar_normals`
            parts, an unknown part; `bad_png`, `bad_exr` (field `exemplar`,
            `exemplar_normals`, `normals[i]`, `guide.position[i]`): an
            uploaded part is not a valid image; `bad_request`: the body could
            not be read (malformed multipart/form-data)
          content:
            application/json:
              schema:
                allOf:
                  - $ref: '#/components/schemas/Error'
                properties:
                  error:
                    properties:
                      code:
                        enum: [bad_json, bad_multipart, bad_png, bad_exr, bad_request]
        '401':
          $ref: '#/components/responses/Unauthorized'
        '403':
          $ref: '#/components/responses/CrossOrigin'
        '413':
          description: |
            `too_large`: the body is over `max_upload_bytes`, or the job
            document over 1 MiB; `too_many_pixels` (field `exemplar`,
            `normals[i]`): an uploaded part is over `max_pixels`;
            `verify_timeout` (the part's field): its chunks did not decode
            within `verify_timeout` seconds
          content:
            application/json:
              schema:
                allOf:
                  - $ref: '#/components/schemas/Error'
                properties:
                  error:
                    properties:
                      code:
                        enum: [too_large, too_many_pixels, exr_too_large, verify_timeout]
        '415':
          $ref: '#/components/responses/UnsupportedMediaType'
        '421':
          $ref: '#/components/responses/Misdirected'
        '422':
          description: |
            `invalid_job` (field: the job field): wrong type, unknown field,
            out of range, over the daemon's `max_frames`, `max_k` or
            `max_job_cost`, a combination the renderer cannot do (the message
            names the accepted range), a sequence whose maps differ in size
            (field `normals[i]`, the first map whose header gives another
            size than `normals[0]`'s, the message naming both assets and
            sizes), an `exemplar_normals` that is no normal map litblit reads
            (a gray PNG, an EXR without the layer) or whose size is not the
            exemplar's (field `exemplar_normals`, the message naming both
            assets and sizes), an `exemplar_normals` whose pixels hold no
            normals (field `exemplar_normals`: decoded at submit as the
            render decodes it, by `exemplar_guide`, on the verification
            pool; the message is the CLI's finding after the asset or the
            part; no job is made, no part stored), an `exemplar_guide` without
            `exemplar_normals` (field `exemplar_guide`); `unknown_asset`
            (field `exemplar`, `exemplar_normals`, `normals[i]`,
            `guide.position[i]`): not an asset id, or no such asset;
            `no_normal_layer` (field `normals[i]` or `exemplar_normals`): a
            `normal` or `exemplar_normals` part is an EXR without a layer the
            normal reader picks (the message names the part and the layers
            it has); `invalid_job` (field `webhook` or `webhook_events`): a
            webhook on a daemon without `webhook_hosts`, to a host not among
            them, or events that are not known;
            `idempotency_key_reused` (field `Idempotency-Key`): the key
            was used in the last 24 hours with another body
          content:
            application/json:
              schema:
                allOf:
                  - $ref: '#/components/schemas/Error'
                properties:
                  error:
                    properties:
                      code:
                        enum: [invalid_job, unknown_asset, no_normal_layer, idempotency_key_reused]
        '409':
          description: '`idempotency_key_in_use`: a request with this Idempotency-Key is still being taken (`Retry-After: 1`)'
          headers:
            Retry-After:
              $ref: '#/components/headers/RetryAfter'
          content:
            application/json:
              schema:
                allOf:
                  - $ref: '#/components/schemas/Error'
                properties:
                  error:
                    properties:
                      code:
                        const: idempotency_key_in_use
        '429':
          description: |
            `queue_full`: `max_queued_jobs` jobs are waiting (`Retry-After:
            5`); `quota_exceeded` (field `frames`): the job's frames would
            put its client (its token, or its address) over
            `max_client_frames` frames queued or rendering (`Retry-After:
            5`); `too_many_uploads`: the uploaded parts (or a JSON job's
            `exemplar_normals`, decoded at submit) could not be checked now
            (see `POST /api/v1/assets`); `too_many_failures`: see the
            security scheme
          headers:
            Retry-After:
              $ref: '#/components/headers/RetryAfter'
          content:
            application/json:
              schema:
                allOf:
                  - $ref: '#/components/schemas/Error'
                properties:
                  error:
                    properties:
                      code:
                        enum: [queue_full, quota_exceeded, too_many_uploads, too_many_failures]
        '500':
          $ref: '#/components/responses/Internal'
        '503':
          $ref: '#/components/responses/UploadUnavailable'
        '507':
          $ref: '#/components/responses/InsufficientStorage'
    get:
      tags: [jobs]
      operationId: listJobs
      summary: The jobs, newest first
      parameters:
        - name: status
          in: query
          description: only the jobs with this status (default all)
          schema:
            type: string
            enum: [queued, running, succeeded, failed, canceled]
        - name: limit
          in: query
          description: at most this many jobs (decimal, no leading zeros)
          schema:
            type: integer
            minimum: 1
            maximum: 1000
            default: 100
        - name: cursor
          in: query
          description: |
            where the page starts: the cursor in the previous page's
            `next` (opaque). Pages are stable while jobs are added: no job
            twice, none skipped.
          schema:
            type: string
            pattern: '^[0-9a-f]{48}$'
      responses:
        '200':
          description: status documents without `spec`, and `next` while more follow
          headers:
            Link:
              description: '`<NEXT>; rel="next"` while more follow (RFC 8288)'
              schema:
                type: string
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/JobList'
        '400':
          description: '`bad_parameter` (field `status`, `limit` or `cursor`): a value outside the above, or an unknown parameter'
          content:
            application/json:
              schema:
                allOf:
                  - $ref: '#/components/schemas/Error'
                required: [error]
                properties:
                  error:
                    required: [field]
                    properties:
                      code:
                        const: bad_parameter
                      field:
                        type: string
        '401':
          $ref: '#/components/responses/Unauthorized'
        '421':
          $ref: '#/components/responses/Misdirected'
        '429':
          $ref: '#/components/responses/TooManyFailures'
        '503':
          $ref: '#/components/responses/Unavailable'

  /api/v1/jobs/{id}:
    parameters:
      - $ref: '#/components/parameters/JobId'
    get:
      tags: [jobs]
      operationId: getJob
      summary: A job's status document
      parameters:
        - $ref: '#/components/parameters/Prefer'
        - $ref: '#/components/parameters/Wait'
      responses:
        '200':
          description: the status document, with `spec` and `outputs`
          headers:
            Preference-Applied:
              $ref: '#/components/headers/PreferenceApplied'
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Job'
        '401':
          $ref: '#/components/responses/Unauthorized'
        '400':
          description: '`bad_parameter` (field `Prefer` or `wait`): a wait that is not 0..60 seconds, or an unknown query parameter'
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Error'
        '404':
          $ref: '#/components/responses/NoSuchJob'
        '421':
          $ref: '#/components/responses/Misdirected'
        '429':
          $ref: '#/components/responses/TooManyFailures'
        '503':
          $ref: '#/components/responses/Unavailable'
    delete:
      tags: [jobs]
      operationId: deleteJob
      summary: Cancel a job and delete it and its files
      description: |
        Answered at once: while frames of the job are still rendering, `GET`
        shows it with status `deleting`, and it goes (answering 404) as soon
        as those frames have ended. The assets it used stay until they
        expire unreferenced.
      responses:
        '204':
          description: deleted, or being deleted
        '401':
          $ref: '#/components/responses/Unauthorized'
        '403':
          $ref: '#/components/responses/CrossOrigin'
        '404':
          $ref: '#/components/responses/NoSuchJob'
        '421':
          $ref: '#/components/responses/Misdirected'
        '429':
          $ref: '#/components/responses/TooManyFailures'

  /api/v1/preview:
    post:
      tags: [jobs]
      operationId: previewFrame
      summary: One frame of a job, small, answered at once as a PNG
      description: |
        Renders frame `frame` of the job document at `size` pixels on its
        longer side: the frame's normal map made smaller by area and the
        exemplar by the same factor, the final layer only; what
        `litblit preview` writes. Nothing is stored and no job is made.
        What the preview prepares (the inputs made smaller, the separated
        exemplar, the clustered map) is cached by the daemon, keyed by
        everything but what each frame reads, so another light, alpha,
        `anchor_grid` or light spots re-render without preparing again
        (`X-Litblit-Preview-Cache: hit`); `exemplar_normals` and
        `exemplar_guide` are part of the key. Previews render on their own
        threads, never behind queued frames; at most `max_previews` at
        once.
      requestBody:
        required: true
        content:
          application/json:
            schema:
              type: object
              required: [job]
              additionalProperties: false
              properties:
                job:
                  $ref: '#/components/schemas/JobDocument'
                frame:
                  description: the frame, 0-based, within the job's frames
                  type: integer
                  minimum: 0
                  maximum: 9999
                  default: 0
                size:
                  description: the longer side in pixels
                  type: integer
                  minimum: 16
                  maximum: 512
                  default: 256
          multipart/form-data:
            schema:
              type: object
              required: [job]
              additionalProperties: false
              properties:
                job:
                  description: |
                    the JSON above ({"job", "frame", "size"}); its job document
                    takes the uploaded files as POST /api/v1/jobs's multipart
                    form does, and they are stored as assets once it is valid
                  type: object
                exemplar:
                  type: string
                  contentMediaType: application/octet-stream
                exemplar_normals:
                  type: string
                  contentMediaType: application/octet-stream
                normal:
                  type: array
                  items:
                    type: string
                    contentMediaType: application/octet-stream
                position:
                  type: array
                  items:
                    type: string
                    contentMediaType: application/octet-stream
            encoding:
              job:
                contentType: application/json
              exemplar:
                contentType: image/png, application/octet-stream
              exemplar_normals:
                contentType: image/png, image/x-exr, application/octet-stream
              normal:
                contentType: image/png, image/x-exr, application/octet-stream
              position:
                contentType: image/png, image/x-exr, application/octet-stream
      responses:
        '200':
          description: the frame's final layer, 8-bit RGBA
          headers:
            Cache-Control:
              description: '`no-store`'
              schema:
                type: string
                const: no-store
            X-Litblit-Preview-Cache:
              description: '`hit` when the preparation came from the cache'
              schema:
                type: string
                enum: [hit, miss]
            Server-Timing:
              description: '`prepare;dur=MS, render;dur=MS`'
              schema:
                type: string
          content:
            image/png:
              schema:
                type: string
                contentMediaType: image/png
        '400':
          description: |
            `bad_json`: the body (or the job part) is not JSON or empty;
            `bad_multipart`, `bad_png`, `bad_exr`, `bad_request`: as for
            POST /api/v1/jobs
          content:
            application/json:
              schema:
                allOf:
                  - $ref: '#/components/schemas/Error'
                properties:
                  error:
                    properties:
                      code:
                        enum: [bad_json, bad_multipart, bad_png, bad_exr, bad_request]
        '401':
          $ref: '#/components/responses/Unauthorized'
        '403':
          $ref: '#/components/responses/CrossOrigin'
        '413':
          description: |
            `too_large`: the body is over 1 MiB (JSON) or max_upload_bytes
            (multipart), or (field `exemplar`) what the preview would
            prepare is larger than the whole preview cache
            (`preview_cache_bytes`), the sizes named; `too_many_pixels`: an
            uploaded part is over max_pixels; `exr_too_large`: an uploaded
            EXR is over a limit of its own (chunk, tile, channels, samples);
            `verify_timeout`: an uploaded part did not decode within
            verify_timeout seconds
          content:
            application/json:
              schema:
                allOf:
                  - $ref: '#/components/schemas/Error'
                properties:
                  error:
                    properties:
                      code:
                        enum: [too_large, too_many_pixels, exr_too_large, verify_timeout]
        '415':
          $ref: '#/components/responses/UnsupportedMediaType'
        '421':
          $ref: '#/components/responses/Misdirected'
        '422':
          description: |
            `invalid_job` (field `frame`, `size`, `job`, an unknown field, or
            the job field): out of range or not a job document; (field
            `exemplar_normals` or `normals[i]`) a map whose pixels hold no
            normals (the painting itself, a photograph), the message saying
            what they look like, as for POST /api/v1/jobs;
            `unknown_asset`: a reference that is no stored asset;
            `no_normal_layer`: as for POST /api/v1/jobs
          content:
            application/json:
              schema:
                allOf:
                  - $ref: '#/components/schemas/Error'
                properties:
                  error:
                    properties:
                      code:
                        enum: [invalid_job, unknown_asset, no_normal_layer]
        '429':
          description: |
            `too_many_previews`: `max_previews` previews are rendering
            (`Retry-After: 1`); `too_many_uploads`: the uploaded parts could
            not be checked now (`Retry-After: 2`); `too_many_failures`: see
            the security scheme
          headers:
            Retry-After:
              $ref: '#/components/headers/RetryAfter'
          content:
            application/json:
              schema:
                allOf:
                  - $ref: '#/components/schemas/Error'
                properties:
                  error:
                    properties:
                      code:
                        enum: [too_many_previews, too_many_uploads, too_many_failures]
        '500':
          $ref: '#/components/responses/Internal'
        '503':
          $ref: '#/components/responses/UploadUnavailable'
        '504':
          description: |
            `timeout`: preparing and rendering the preview took longer than
            `preview_timeout` (litblitd.conf, default 10 s); it stopped and
            its thread is free again. The same request again takes as
            long; a smaller exemplar, size or `sigma` is faster.
          content:
            application/json:
              schema:
                allOf:
                  - $ref: '#/components/schemas/Error'
                properties:
                  error:
                    properties:
                      code:
                        const: timeout
        '507':
          $ref: '#/components/responses/InsufficientStorage'

  /api/v1/jobs/{id}/cancel:
    parameters:
      - $ref: '#/components/parameters/JobId'
    post:
      tags: [jobs]
      operationId: cancelJob
      summary: Cancel a queued or running job
      description: |
        Frames being rendered finish, no new ones start, the frames already
        rendered stay. Cancelling a job that has ended is not an error: the
        document shows how it ended.
      responses:
        '200':
          description: the status document
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Job'
        '401':
          $ref: '#/components/responses/Unauthorized'
        '403':
          $ref: '#/components/responses/CrossOrigin'
        '404':
          $ref: '#/components/responses/NoSuchJob'
        '421':
          $ref: '#/components/responses/Misdirected'
        '429':
          $ref: '#/components/responses/TooManyFailures'
        '503':
          $ref: '#/components/responses/Unavailable'

  /api/v1/jobs/{id}/events:
    parameters:
      - $ref: '#/components/parameters/JobId'
    get:
      tags: [jobs]
      operationId: jobEvents
      summary: The job's progress as Server-Sent Events
      description: |
        Events are numbered from 1 in the order they happened; a connection
        gets every event after `Last-Event-ID` (or `last_event_id`, or from
        the start), then new ones as they happen. The stream begins with
        `retry: 3000`; each event is `id: N`, `event: progress|frame|done`
        and one `data:` line of JSON (`x-events` names its schema). `done`
        is the last event: the server ends the stream after it, and a
        connection that has seen it already ends at once. A comment line
        `: keep-alive` comes every 15 s while nothing happens.
      parameters:
        - name: Last-Event-ID
          in: header
          description: the last event seen; wins over `last_event_id`
          schema:
            $ref: '#/components/schemas/EventNumber'
        - name: last_event_id
          in: query
          description: the last event seen (for clients that cannot set headers)
          schema:
            $ref: '#/components/schemas/EventNumber'
      responses:
        '200':
          description: the event stream
          headers:
            Cache-Control:
              required: true
              schema:
                type: string
                const: no-cache
          content:
            text/event-stream:
              schema:
                type: string
                description: Server-Sent Events (https://html.spec.whatwg.org/multipage/server-sent-events.html)
              x-events:
                progress:
                  $ref: '#/components/schemas/ProgressEvent'
                frame:
                  $ref: '#/components/schemas/FrameEvent'
                done:
                  $ref: '#/components/schemas/DoneEvent'
        '400':
          description: '`bad_parameter` (field `Last-Event-ID` or `last_event_id`): not a decimal event number'
          content:
            application/json:
              schema:
                allOf:
                  - $ref: '#/components/schemas/Error'
                properties:
                  error:
                    required: [field]
                    properties:
                      code:
                        const: bad_parameter
                      field:
                        enum: [Last-Event-ID, last_event_id]
        '401':
          $ref: '#/components/responses/Unauthorized'
        '404':
          $ref: '#/components/responses/NoSuchJob'
        '421':
          $ref: '#/components/responses/Misdirected'
        '429':
          description: |
            `too_many_streams`: `max_event_streams` streams are open already
            (`Retry-After: 5`; poll the job instead); `too_many_failures`:
            see the security scheme
          headers:
            Retry-After:
              $ref: '#/components/headers/RetryAfter'
          content:
            application/json:
              schema:
                allOf:
                  - $ref: '#/components/schemas/Error'
                properties:
                  error:
                    properties:
                      code:
                        enum: [too_many_streams, too_many_failures]
        '503':
          description: '`shutting_down`: the daemon is stopping; `out_of_memory`'
          headers:
            Retry-After:
              $ref: '#/components/headers/RetryAfter'
          content:
            application/json:
              schema:
                allOf:
                  - $ref: '#/components/schemas/Error'
                properties:
                  error:
                    properties:
                      code:
                        enum: [shutting_down, out_of_memory]

  /api/v1/jobs/{id}/frames/{n}.png:
    parameters:
      - $ref: '#/components/parameters/JobId'
      - name: n
        in: path
        required: true
        description: the frame number, 0-based, decimal, no leading zeros
        schema:
          type: integer
          minimum: 0
    get:
      tags: [frames]
      operationId: getFrame
      summary: One rendered frame, as soon as it is on disk
      description: |
        Byte-identical to what `litblit render` writes for the same job.
      parameters:
        - name: layer
          in: query
          description: one of the layers the job renders (its `layers`)
          schema:
            allOf:
              - $ref: '#/components/schemas/LayerName'
            default: final
        - $ref: '#/components/parameters/IfNoneMatch'
      responses:
        '200':
          description: the PNG
          headers:
            ETag:
              required: true
              description: '`"<job id>-<layer>-<n>"`'
              schema:
                type: string
                pattern: '^"[0-9a-f]{32}-(final|base|detail|clusters|labels|guidance)-(0|[1-9][0-9]*)"$'
            Cache-Control:
              required: true
              schema:
                type: string
                const: private, max-age=86400, immutable
          content:
            image/png:
              schema:
                type: string
                contentMediaType: image/png
        '304':
          $ref: '#/components/responses/NotModified'
        '400':
          description: '`bad_parameter` (field `layer`): not a layer name'
          content:
            application/json:
              schema:
                allOf:
                  - $ref: '#/components/schemas/Error'
                properties:
                  error:
                    required: [field]
                    properties:
                      code:
                        const: bad_parameter
                      field:
                        const: layer
        '401':
          $ref: '#/components/responses/Unauthorized'
        '404':
          description: |
            `no_such_job`; `no_such_frame`: `n` is not a frame of the job
            (`0..frames-1`); `layer_not_rendered` (field `layer`): the job does
            not render that layer (the message lists those it does);
            `frame_not_ready`: not rendered yet (the message says how far the
            job is)
          content:
            application/json:
              schema:
                allOf:
                  - $ref: '#/components/schemas/Error'
                properties:
                  error:
                    properties:
                      code:
                        enum: [no_such_job, no_such_frame, layer_not_rendered, frame_not_ready]
        '421':
          $ref: '#/components/responses/Misdirected'
        '429':
          $ref: '#/components/responses/TooManyFailures'
        '500':
          $ref: '#/components/responses/Internal'
        '503':
          $ref: '#/components/responses/Unavailable'

  /api/v1/jobs/{id}/frames.zip:
    parameters:
      - $ref: '#/components/parameters/JobId'
    get:
      tags: [frames]
      operationId: getFramesZip
      summary: Every frame rendered so far, all its layers, as one zip
      description: |
        Streamed as it is written (chunked, no `Content-Length`; the PNGs are
        stored, not compressed again). Entries are `<name>/frame_0000.png`
        for the final layer and `<name>/<layer>_0000.png` for the others;
        `<name>` is the job's name with characters other than letters,
        digits, `.`, `-`, `_` replaced by `_`, or the job id when it has none.
      responses:
        '200':
          description: the zip
          headers:
            Content-Disposition:
              required: true
              schema:
                type: string
                pattern: '^attachment; filename="[A-Za-z0-9._-]+\.zip"$'
            Cache-Control:
              required: true
              schema:
                type: string
                const: no-store
          content:
            application/zip:
              schema:
                type: string
                contentMediaType: application/zip
        '401':
          $ref: '#/components/responses/Unauthorized'
        '404':
          description: '`no_such_job`; `no_frames`: no frame rendered yet'
          content:
            application/json:
              schema:
                allOf:
                  - $ref: '#/components/schemas/Error'
                properties:
                  error:
                    properties:
                      code:
                        enum: [no_such_job, no_frames]
        '421':
          $ref: '#/components/responses/Misdirected'
        '429':
          $ref: '#/components/responses/TooManyFailures'
        '500':
          $ref: '#/components/responses/Internal'
        '503':
          $ref: '#/components/responses/Unavailable'

  /api/v1/jobs/{id}/animation.{format}:
    parameters:
      - $ref: '#/components/parameters/JobId'
      - name: format
        in: path
        required: true
        description: |
          `webp`: animated WebP (libwebp), lossless by default, with alpha,
          looping forever: what the browser form's player plays. `mp4`: H.264
          yuv420p on `background` (no alpha). `webm`: VP9 with alpha
          (yuva420p). `gif`: one palette made for the animation,
          transparency, looping forever; at most 50 fps.
        schema:
          type: string
          enum: [webp, mp4, webm, gif]
    get:
      tags: [frames]
      operationId: getAnimation
      summary: A succeeded job's frames of one layer as an animation
      description: |
        Made once, after the job has succeeded, on the worker pool (at most
        `max_exports` at once, ahead of queued frames) by `litblit encode`;
        never on an HTTP thread. The first request queues the encode and,
        like every request while it runs, is answered `202` with
        `Retry-After`: ask again. The file is then kept in the job's folder
        (at most 8 variants a job, the oldest going first once it is 10
        minutes old; until then another variant is 429) and deleted with
        the job. `quality` goes in steps of 10. `HEAD` never starts an
        encode: 200 or 202 as GET would, else 404 `not_made`. At the job's `fps`. Frames from odd sizes are padded to even
        ones for MP4 and WebM (4:2:0 chroma). With `?wait=N` (or `Prefer:
        wait=N`) the answer waits until the file is made (at most N
        seconds), so `curl -fsS -OJ '.../animation.mp4?wait=60'` saves the
        file, not a 202.
      parameters:
        - $ref: '#/components/parameters/Prefer'
        - $ref: '#/components/parameters/Wait'
        - name: layer
          in: query
          description: one of the layers the job renders (its `layers`)
          schema:
            allOf:
              - $ref: '#/components/schemas/LayerName'
            default: final
        - name: quality
          in: query
          description: |
            0..100, higher is better: WebP lossy at that quality (alpha kept
            lossless), MP4 CRF 51..1, WebM CRF 63..0. Absent: the format's
            default (WebP lossless, MP4 CRF 18, WebM CRF 24). GIF ignores it.
          schema:
            type: string
            pattern: '^[0-9]+$'
        - name: background
          in: query
          description: RRGGBB in hex (a leading `#` allowed); what MP4's frames are put on. The other formats keep alpha and ignore it.
          schema:
            type: string
            pattern: '^#?[0-9A-Fa-f]{6}$'
            default: ffffff
        - $ref: '#/components/parameters/IfNoneMatch'
        - name: Range
          in: header
          description: one byte range (`bytes=A-B`, `bytes=A-`, `bytes=-N`); several are answered with the whole file
          schema:
            type: string
        - name: If-Range
          in: header
          description: the range only if the file still has this entity tag
          schema:
            type: string
      responses:
        '200':
          description: the animation
          headers:
            ETag:
              required: true
              description: '`"<job id>-<variant>-<size>-<mtime>"`'
              schema:
                type: string
                pattern: '^"[0-9a-f]{32}-[a-z0-9_.-]+"$'
            Content-Disposition:
              required: true
              schema:
                type: string
                pattern: '^attachment; filename="[A-Za-z0-9._-]+-(final|base|detail|clusters|labels|guidance)\.(webp|mp4|webm|gif)"$'
            Accept-Ranges:
              required: true
              schema:
                type: string
                const: bytes
            Cache-Control:
              required: true
              schema:
                type: string
                const: private, max-age=86400
          content:
            image/webp:
              schema:
                type: string
                contentMediaType: image/webp
            video/mp4:
              schema:
                type: string
                contentMediaType: video/mp4
            video/webm:
              schema:
                type: string
                contentMediaType: video/webm
            image/gif:
              schema:
                type: string
                contentMediaType: image/gif
        '202':
          description: queued or encoding; ask again after `Retry-After` seconds
          headers:
            Retry-After:
              required: true
              schema:
                type: string
                const: '1'
          content:
            application/json:
              schema:
                type: object
                required: [status, job, format, layer]
                additionalProperties: false
                properties:
                  status:
                    type: string
                    enum: [queued, encoding]
                  job:
                    $ref: '#/components/schemas/JobId'
                  format:
                    type: string
                    enum: [webp, mp4, webm, gif]
                  layer:
                    $ref: '#/components/schemas/LayerName'
        '206':
          description: the byte range asked for (`Content-Range`)
          headers:
            Content-Range:
              required: true
              schema:
                type: string
                pattern: '^bytes [0-9]+-[0-9]+/[0-9]+$'
        '304':
          $ref: '#/components/responses/NotModified'
        '401':
          $ref: '#/components/responses/Unauthorized'
        '404':
          description: '`no_such_job`; `not_made` (HEAD only: the animation is neither made nor pending; HEAD never starts an encode, a GET does)'
          content:
            application/json:
              schema:
                allOf:
                  - $ref: '#/components/schemas/Error'
                properties:
                  error:
                    properties:
                      code:
                        enum: [no_such_job, not_made]
        '409':
          description: |
            `not_ready`: the job has not succeeded (queued or running: the
            message says how far it is; failed or canceled: it never will);
            `layer_not_rendered` (field `layer`): the job does not render that
            layer (the message lists those it does)
          content:
            application/json:
              schema:
                allOf:
                  - $ref: '#/components/schemas/Error'
                properties:
                  error:
                    properties:
                      code:
                        enum: [not_ready, layer_not_rendered]
        '416':
          description: '`range_not_satisfiable`: no byte of the range is in the file (`Content-Range: bytes */<size>`)'
          content:
            application/json:
              schema:
                allOf:
                  - $ref: '#/components/schemas/Error'
                properties:
                  error:
                    properties:
                      code:
                        const: range_not_satisfiable
        '421':
          $ref: '#/components/responses/Misdirected'
        '422':
          description: |
            `invalid_export`, naming the parameter (`format`, `layer`,
            `quality`, `background`, `fps`) when there is one: a format or
            value not accepted, a format that cannot hold the job (a GIF over
            50 fps, an MP4 over 16384 pixels a side), or an animation over
            `max_job_cost` (megapixels x frames)
          content:
            application/json:
              schema:
                allOf:
                  - $ref: '#/components/schemas/Error'
                properties:
                  error:
                    properties:
                      code:
                        const: invalid_export
        '429':
          description: '`too_many_exports`: 32 encodes are pending, or this client has its share of them (`client_share`), or the job keeps 8 variants all made in the last 10 minutes; retry after `Retry-After`; or `too_many_failures`'
          headers:
            Retry-After:
              required: true
              schema:
                type: string
          content:
            application/json:
              schema:
                allOf:
                  - $ref: '#/components/schemas/Error'
                properties:
                  error:
                    properties:
                      code:
                        enum: [too_many_exports, too_many_failures]
        '500':
          description: '`export_failed`: the encoder failed (the message says why; the next request tries again); `internal`, `store_failed`'
          content:
            application/json:
              schema:
                allOf:
                  - $ref: '#/components/schemas/Error'
                properties:
                  error:
                    properties:
                      code:
                        enum: [export_failed, internal, store_failed]
        '503':
          $ref: '#/components/responses/Unavailable'

  /api/v1/info:
    get:
      tags: [operations]
      operationId: getInfo
      summary: Version, limits, and the job document's defaults and ranges
      responses:
        '200':
          description: the service description
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Info'
        '401':
          $ref: '#/components/responses/Unauthorized'
        '421':
          $ref: '#/components/responses/Misdirected'
        '429':
          $ref: '#/components/responses/TooManyFailures'
        '503':
          $ref: '#/components/responses/Unavailable'

  /api/v1/openapi.json:
    get:
      tags: [operations]
      operationId: getOpenAPI
      summary: This document, as JSON
      security: []
      parameters:
        - $ref: '#/components/parameters/IfNoneMatch'
      responses:
        '200':
          description: the OpenAPI 3.1 description of this API
            (`info.version` the daemon's version, or "0" under
            `server_tokens = off`)
          headers:
            ETag:
              $ref: '#/components/headers/ContentETag'
            Cache-Control:
              $ref: '#/components/headers/NoCache'
          content:
            application/json:
              schema:
                type: object
                required: [openapi, info, paths, components]
                properties:
                  openapi:
                    type: string
                    pattern: '^3\.1\.\d+$'
        '304':
          $ref: '#/components/responses/NotModified'
        '421':
          $ref: '#/components/responses/Misdirected'

  /healthz:
    get:
      tags: [operations]
      operationId: healthz
      summary: Liveness
      security: []
      responses:
        '200':
          description: the process serves HTTP
          content:
            application/json:
              schema:
                type: object
                required: [status]
                additionalProperties: false
                properties:
                  status:
                    const: ok
        '421':
          $ref: '#/components/responses/Misdirected'
        '503':
          $ref: '#/components/responses/Unavailable'

  /readyz:
    get:
      tags: [operations]
      operationId: readyz
      summary: Readiness
      security: []
      responses:
        '200':
          description: the state dir is writable and the render workers are up
          content:
            application/json:
              schema:
                type: object
                required: [status]
                additionalProperties: false
                properties:
                  status:
                    const: ready
        '421':
          $ref: '#/components/responses/Misdirected'
        '503':
          description: '`not_ready`: the message says why (state dir not writable, no render worker)'
          headers:
            Retry-After:
              $ref: '#/components/headers/RetryAfter'
          content:
            application/json:
              schema:
                allOf:
                  - $ref: '#/components/schemas/Error'
                properties:
                  error:
                    properties:
                      code:
                        enum: [not_ready, out_of_memory]

  /metrics:
    get:
      tags: [operations]
      operationId: metrics
      summary: Prometheus metrics
      description: |
        Jobs by status (`litblit_jobs`), frames rendered, the frame render
        time histogram, queue depth, busy and total workers, HTTP requests by
        status code, open HTTP connections and the limit in effect, the heap
        in use (`litblit_heap_bytes`, when the allocator tells) and
        `process_start_time_seconds`.
      responses:
        '200':
          description: the metrics, Prometheus text format 0.0.4
          headers:
            Cache-Control:
              required: true
              schema:
                type: string
                const: no-store
          content:
            text/plain; version=0.0.4; charset=utf-8:
              schema:
                type: string
                pattern: '^# HELP litblit_jobs '
        '401':
          $ref: '#/components/responses/Unauthorized'
        '421':
          $ref: '#/components/responses/Misdirected'
        '429':
          $ref: '#/components/responses/TooManyFailures'
        '503':
          description: '`unavailable`: out of memory building the answer'
          headers:
            Retry-After:
              $ref: '#/components/headers/RetryAfter'
          content:
            application/json:
              schema:
                allOf:
                  - $ref: '#/components/schemas/Error'
                properties:
                  error:
                    properties:
                      code:
                        enum: [unavailable, out_of_memory]

  /:
    get:
      tags: [form]
      operationId: formIndex
      summary: The browser form (index.html of www_dir)
      security: []
      parameters:
        - $ref: '#/components/parameters/IfNoneMatch'
      responses:
        '200':
          description: the page, with a strict Content-Security-Policy
          headers:
            ETag:
              $ref: '#/components/headers/ContentETag'
            Cache-Control:
              $ref: '#/components/headers/NoCache'
            Content-Security-Policy:
              required: true
              schema:
                type: string
            X-Frame-Options:
              required: true
              schema:
                type: string
                const: DENY
          content:
            text/html; charset=utf-8:
              schema:
                type: string
        '304':
          $ref: '#/components/responses/NotModified'
        '404':
          $ref: '#/components/responses/NotFound'
        '421':
          $ref: '#/components/responses/Misdirected'

  /{file}:
    parameters:
      - name: file
        in: path
        required: true
        description: |
          a plain file name in www_dir (no `/`, no leading `.`, no `..`, no
          control bytes or backslashes: anything else is 404)
        schema:
          type: string
    get:
      tags: [form]
      operationId: formFile
      summary: One static file of the browser form
      description: |
        The content type follows the extension (`.html`, `.css`, `.js`,
        `.json`, `.png`, `.svg`, ...; `application/octet-stream` for others).
        HTML pages carry the same Content-Security-Policy as `/`.
      security: []
      parameters:
        - $ref: '#/components/parameters/IfNoneMatch'
      responses:
        '200':
          description: the file
          headers:
            ETag:
              $ref: '#/components/headers/ContentETag'
            Cache-Control:
              $ref: '#/components/headers/NoCache'
          content:
            '*/*':
              schema:
                type: string
        '304':
          $ref: '#/components/responses/NotModified'
        '404':
          $ref: '#/components/responses/NotFound'
        '421':
          $ref: '#/components/responses/Misdirected'

webhooks:
  jobEvent:
    post:
      summary: A job ended (or progressed), POSTed to its `webhook`
      description: |
        Per the Standard Webhooks specification: `webhook-id` (the same on
        every try of one message), `webhook-timestamp` (Unix seconds) and
        `webhook-signature: v1,<base64 of HMAC-SHA256(key, id + "." +
        timestamp + "." + body)>`, the key being the bytes of the daemon's
        `webhook_secret` after `whsec_`. Delivered from a thread of its
        own, 10 s a try, never following a redirect, only to an address of
        `webhook_hosts`; anything but a 2xx is tried again after 5 s, 1
        min, 10 min and 1 h. Pending deliveries survive a restart.
      parameters:
        - name: webhook-id
          in: header
          required: true
          schema:
            type: string
            pattern: '^msg_[0-9a-f]{32}$'
        - name: webhook-timestamp
          in: header
          required: true
          schema:
            type: string
            pattern: '^[0-9]+$'
        - name: webhook-signature
          in: header
          required: true
          schema:
            type: string
            pattern: '^v1,'
      requestBody:
        required: true
        content:
          application/json:
            schema:
              $ref: '#/components/schemas/Job'
      responses:
        '200':
          description: any 2xx ends the delivery

components:
  securitySchemes:
    bearerAuth:
      type: http
      scheme: bearer
      description: |
        One of the tokens of the daemon's `tokens_file` (one per line). Needed
        only when the daemon has one (`GET /api/v1/info` says `"auth":
        true`); a daemon without tokens ignores the header. Missing or wrong:
        `401 unauthorized` with `WWW-Authenticate: Bearer realm="litblitd"`
        (`, error="invalid_token"` for a wrong one). Ten wrong tokens from
        one address within a minute: `429 too_many_failures` with
        `Retry-After` (1 s, doubling to 300 s), whatever it sends.

  parameters:
    AssetId:
      name: id
      in: path
      required: true
      description: '`sha256:` and 64 lowercase hex digits; anything else is "not found"'
      schema:
        $ref: '#/components/schemas/AssetId'
    JobId:
      name: id
      in: path
      required: true
      description: 32 lowercase hex digits; anything else is "not found"
      schema:
        $ref: '#/components/schemas/JobId'
    IfNoneMatch:
      name: If-None-Match
      in: header
      description: entity tags (or `*`); a match gives 304
      schema:
        type: string
    Prefer:
      name: Prefer
      in: header
      description: |
        `wait=N` (RFC 7240; among other preferences, e.g. `respond-async,
        wait=10`): answer when the job ends or the file is made, or after
        N seconds (at most 60) with the answer of that moment. The
        connection is held without an HTTP thread. A malformed N is 400
        `bad_parameter` (field `Prefer`).
      schema:
        type: string
    Wait:
      name: wait
      in: query
      description: 'the same as `Prefer: wait=N` (it wins over the header); 0..60 seconds'
      schema:
        type: integer
        minimum: 0
        maximum: 60

  headers:
    AssetLocation:
      required: true
      description: '`/api/v1/assets/<id>`'
      schema:
        type: string
        pattern: '^/api/v1/assets/sha256:[0-9a-f]{64}$'
    JobLocation:
      required: true
      description: '`/api/v1/jobs/<id>`'
      schema:
        type: string
        pattern: '^/api/v1/jobs/[0-9a-f]{32}$'
    PreferenceApplied:
      description: '`wait=N` when the answer waited (Prefer: wait or ?wait)'
      schema:
        type: string
        pattern: '^wait=[0-9]+$'
    RetryAfter:
      required: true
      description: seconds to wait before trying again
      schema:
        type: integer
        minimum: 1
    ContentETag:
      required: true
      description: a strong entity tag of the content; send it back in If-None-Match
      schema:
        type: string
        pattern: '^"[^"]+"$'
    NoCache:
      required: true
      description: revalidate before each use
      schema:
        type: string
        const: no-cache

  responses:
    NotModified:
      description: '`If-None-Match` named the current entity tag: no body'
      headers:
        ETag:
          required: true
          schema:
            type: string
            pattern: '^"[^"]+"$'
        Cache-Control:
          description: as the 200 answer's
          required: true
          schema:
            type: string
    Unauthorized:
      description: '`unauthorized`: the daemon has tokens and the request has none, or a wrong one'
      headers:
        WWW-Authenticate:
          required: true
          schema:
            type: string
            enum:
              - Bearer realm="litblitd"
              - Bearer realm="litblitd", error="invalid_token"
      content:
        application/json:
          schema:
            allOf:
              - $ref: '#/components/schemas/Error'
            properties:
              error:
                properties:
                  code:
                    const: unauthorized
    TooManyUploads:
      description: |
        `too_many_uploads`: `verify_threads` uploads are being checked and
        `verify_queue` more wait (`Retry-After: 2`); `too_many_failures`:
        see the security scheme
      headers:
        Retry-After:
          $ref: '#/components/headers/RetryAfter'
      content:
        application/json:
          schema:
            allOf:
              - $ref: '#/components/schemas/Error'
            properties:
              error:
                properties:
                  code:
                    enum: [too_many_uploads, too_many_failures]
    UploadUnavailable:
      description: |
        `shutting_down`: the daemon is stopping (an upload's check was
        stopped); `out_of_memory`: out of memory or resources; retry later
      headers:
        Retry-After:
          $ref: '#/components/headers/RetryAfter'
      content:
        application/json:
          schema:
            allOf:
              - $ref: '#/components/schemas/Error'
            properties:
              error:
                properties:
                  code:
                    enum: [shutting_down, out_of_memory, unavailable]
    TooManyFailures:
      description: '`too_many_failures`: ten wrong tokens from this address within a minute'
      headers:
        Retry-After:
          $ref: '#/components/headers/RetryAfter'
      content:
        application/json:
          schema:
            allOf:
              - $ref: '#/components/schemas/Error'
            properties:
              error:
                properties:
                  code:
                    const: too_many_failures
    CrossOrigin:
      description: |
        `cross_origin`: a POST or DELETE from a page of another origin that
        `cors_origins` does not list
      content:
        application/json:
          schema:
            allOf:
              - $ref: '#/components/schemas/Error'
            properties:
              error:
                properties:
                  code:
                    const: cross_origin
    Misdirected:
      description: |
        `misdirected_request`: the Host header names a host this daemon does
        not answer to (not an address, `localhost` or an `allowed_hosts` name)
      content:
        application/json:
          schema:
            allOf:
              - $ref: '#/components/schemas/Error'
            properties:
              error:
                properties:
                  code:
                    const: misdirected_request
    NotFound:
      description: '`not_found`: no such path or file'
      content:
        application/json:
          schema:
            allOf:
              - $ref: '#/components/schemas/Error'
            properties:
              error:
                properties:
                  code:
                    const: not_found
    NoSuchJob:
      description: '`no_such_job`: no such job (also for anything that is not a job id, and for another token''s job)'
      content:
        application/json:
          schema:
            allOf:
              - $ref: '#/components/schemas/Error'
            properties:
              error:
                properties:
                  code:
                    const: no_such_job
    MethodNotAllowed:
      description: |
        `method_not_allowed`: the path exists with other methods (not an
        operation of its own: any path here answers it for a method it does
        not list)
      headers:
        Allow:
          required: true
          description: the methods of the path, comma-separated (`HEAD` with `GET`)
          schema:
            type: string
      content:
        application/json:
          schema:
            allOf:
              - $ref: '#/components/schemas/Error'
            properties:
              error:
                properties:
                  code:
                    const: method_not_allowed
    UnsupportedMediaType:
      description: '`unsupported_media_type`: a Content-Type this operation does not take'
      content:
        application/json:
          schema:
            allOf:
              - $ref: '#/components/schemas/Error'
            properties:
              error:
                properties:
                  code:
                    const: unsupported_media_type
    Internal:
      description: '`internal` (a bug) or `store_failed` (the state dir could not be read or written)'
      content:
        application/json:
          schema:
            allOf:
              - $ref: '#/components/schemas/Error'
            properties:
              error:
                properties:
                  code:
                    enum: [internal, store_failed]
    Unavailable:
      description: '`out_of_memory`: out of memory or resources; retry later'
      headers:
        Retry-After:
          $ref: '#/components/headers/RetryAfter'
      content:
        application/json:
          schema:
            allOf:
              - $ref: '#/components/schemas/Error'
            properties:
              error:
                properties:
                  code:
                    enum: [out_of_memory, unavailable]
    InsufficientStorage:
      description: |
        `insufficient_storage`: the state dir's disk (or quota) is full,
        or it is at its `max_store_bytes` budget with no unreferenced asset
        left to evict; nothing was kept, retry once space is freed
      headers:
        Retry-After:
          $ref: '#/components/headers/RetryAfter'
      content:
        application/json:
          schema:
            allOf:
              - $ref: '#/components/schemas/Error'
            properties:
              error:
                properties:
                  code:
                    const: insufficient_storage

  schemas:
    # ---- errors ----
    Error:
      description: every 4xx and 5xx answer
      type: object
      required: [error]
      additionalProperties: false
      properties:
        error:
          type: object
          required: [code, message]
          additionalProperties: false
          properties:
            code:
              $ref: '#/components/schemas/ErrorCode'
            message:
              description: for people; valid UTF-8 (a byte of no character in what it quotes appears as `\xNN`)
              type: string
            field:
              description: the job field (`params.k`, `normals[2]`) or request parameter at fault
              type: string
              minLength: 1
    ErrorCode:
      description: |
        Stable, for programs. `forbidden` and `conflict` are the HTTP layer's
        names of 403 and 409 for an error without a code of its own; no
        endpoint answers them today.
      type: string
      enum:
        - bad_request
        - bad_json
        - bad_multipart
        - bad_parameter
        - bad_png
        - bad_exr
        - unauthorized
        - forbidden
        - cross_origin
        - not_found
        - no_such_asset
        - no_such_job
        - no_such_frame
        - no_frames
        - layer_not_rendered
        - frame_not_ready
        - range_not_satisfiable
        - invalid_export
        - too_many_exports
        - not_made
        - export_failed
        - method_not_allowed
        - conflict
        - too_large
        - too_many_pixels
        - exr_too_large
        - unsupported_media_type
        - misdirected_request
        - invalid_job
        - unknown_asset
        - queue_full
        - quota_exceeded
        - idempotency_key_reused
        - idempotency_key_in_use
        - too_many_idempotency_keys
        - too_many_previews
        - too_many_uploads
        - verify_timeout
        - no_normal_layer
        - not_normal_map
        - too_many_streams
        - too_many_failures
        - internal
        - store_failed
        - unavailable
        - out_of_memory
        - not_ready
        - shutting_down
        - insufficient_storage
        - timeout

    # ---- ids and small types ----
    AssetId:
      type: string
      pattern: '^sha256:[0-9a-f]{64}$'
    JobId:
      type: string
      pattern: '^[0-9a-f]{32}$'
    Timestamp:
      description: RFC 3339, UTC, whole seconds
      type: string
      format: date-time
      pattern: '^[0-9]{4}-[0-9]{2}-[0-9]{2}T[0-9]{2}:[0-9]{2}:[0-9]{2}Z$'
    FrameUrl:
      type: string
      pattern: '^/api/v1/jobs/[0-9a-f]{32}/frames/(0|[1-9][0-9]*)\.png$'
    EventNumber:
      description: a decimal event number
      type: string
      pattern: '^[0-9]+$'
    LayerName:
      type: string
      enum: [final, base, detail, clusters, labels, guidance]
    ModeName:
      type: string
      enum: [multilayer, litsphere, styleblit]
    JobStatus:
      description: |
        `queued` → `running` → `succeeded`, `failed` (with `error`) or
        `canceled`; `deleting` while a deleted job's frames in progress end
      type: string
      enum: [queued, running, succeeded, failed, canceled, deleting]
    Progress:
      type: object
      required: [done, total]
      additionalProperties: false
      properties:
        done:
          description: frames rendered
          type: integer
          minimum: 0
        total:
          description: frames of the job
          type: integer
          minimum: 1
    Warnings:
      description: |
        what is wrong with the inputs, found when they are decoded, the job
        rendering all the same: what the first normal map's normals suggest
        about its conventions, each naming the key to change; a map whose
        vectors are not unit length where it is covered, an exemplar that
        is not square, whose painted area is not the inscribed disc or that
        looks like a normal map, each starting with the field and its
        asset (`exemplar: asset sha256:...: ...`) and saying what was
        expected; `[]` when none
      type: array
      items:
        type: string
        minLength: 1

    # ---- assets ----
    Asset:
      type: object
      required: [id, type, width, height, channels, bit_depth, bytes]
      additionalProperties: false
      properties:
        id:
          $ref: '#/components/schemas/AssetId'
        type:
          type: string
          enum: [image/png, image/x-exr]
        width:
          type: integer
          minimum: 1
        height:
          type: integer
          minimum: 1
        channels:
          description: samples as decoded (a palette PNG 3, or 4 with transparency; an EXR the channels of its first part)
          type: integer
          minimum: 1
          maximum: 1024
        bit_depth:
          description: the stored depth (an EXR 16 when every channel is half, else 32)
          type: integer
          enum: [1, 2, 4, 8, 16, 32]
        bytes:
          type: integer
          minimum: 1

    # ---- jobs ----
    JobFields:
      description: what the status document and the list entry share
      type: object
      required: [id, name, status, progress, created_at, started_at, finished_at, error, warnings, frames]
      properties:
        id:
          $ref: '#/components/schemas/JobId'
        name:
          description: the job's name, `""` when it has none
          type: string
          maxLength: 127
        status:
          $ref: '#/components/schemas/JobStatus'
        progress:
          $ref: '#/components/schemas/Progress'
        created_at:
          $ref: '#/components/schemas/Timestamp'
        started_at:
          oneOf:
            - $ref: '#/components/schemas/Timestamp'
            - type: 'null'
        finished_at:
          oneOf:
            - $ref: '#/components/schemas/Timestamp'
            - type: 'null'
        error:
          description: why the job failed (the first failure), else null
          type: [string, 'null']
        warnings:
          $ref: '#/components/schemas/Warnings'
        frames:
          description: the frames rendered so far (all their layers on disk), ascending
          type: array
          items:
            type: object
            required: [index, url]
            additionalProperties: false
            properties:
              index:
                type: integer
                minimum: 0
              url:
                $ref: '#/components/schemas/FrameUrl'
        spec:
          $ref: '#/components/schemas/JobSpec'
    Job:
      description: a job's status document
      allOf:
        - $ref: '#/components/schemas/JobFields'
      required: [spec, outputs]
      properties:
        outputs:
          $ref: '#/components/schemas/Outputs'
        webhook:
          $ref: '#/components/schemas/WebhookStatus'
      unevaluatedProperties: false
    Outputs:
      description: |
        every output of the job and its URL (absolute with the daemon's
        `public_url`): each layer's frame URL template (`{n}` the frame
        number) and frames done, the zip, the animations (final layer, the
        defaults: `?layer=` and the rest make others) and whether each is
        made
      type: object
      required: [layers, zip, animations]
      additionalProperties: false
      properties:
        layers:
          type: object
          propertyNames:
            $ref: '#/components/schemas/LayerName'
          additionalProperties:
            type: object
            required: [url, frames_done]
            additionalProperties: false
            properties:
              url:
                type: string
              frames_done:
                type: integer
                minimum: 0
        zip:
          type: string
        animations:
          type: array
          items:
            type: object
            required: [format, url, made]
            additionalProperties: false
            properties:
              format:
                type: string
                enum: [webp, mp4, webm, gif]
              url:
                type: string
              made:
                type: boolean
    WebhookStatus:
      description: a job's webhook and how its delivery stands
      type: object
      required: [url, events, attempts, last_status, delivered]
      additionalProperties: false
      properties:
        url:
          type: string
        events:
          type: array
          items:
            $ref: '#/components/schemas/WebhookEvent'
        attempts:
          description: deliveries tried (retries included)
          type: integer
          minimum: 0
        last_status:
          description: the HTTP status of the last try, 0 when none answered (or none yet)
          type: integer
          minimum: 0
        delivered:
          description: the job's end was delivered (a 2xx answer)
          type: boolean
    WebhookEvent:
      type: string
      enum: [succeeded, failed, canceled, progress]
    JobSummary:
      description: a job in the list (the status document without `spec`)
      allOf:
        - $ref: '#/components/schemas/JobFields'
      # the same twice: `not` for validators, `spec: false` for generated
      # types (openapi-typescript makes it `spec?: never`)
      not:
        required: [spec]
      properties:
        spec: false
      unevaluatedProperties: false
    JobList:
      type: object
      required: [jobs]
      additionalProperties: false
      properties:
        next:
          description: the next page's URL, absent on the last page
          type: string
        jobs:
          description: newest first
          type: array
          maxItems: 1000
          items:
            $ref: '#/components/schemas/JobSummary'

    # ---- the job document (litblit(1), JOB FILE; GET /api/v1/info) ----
    JobDocument:
      description: |
        The document `litblit render` reads, with asset ids in place of file
        paths. Unknown fields are refused (422 `invalid_job` naming the
        field); so is any value outside the ranges here or beyond the
        daemon's `max_frames`, `max_k` and `max_job_cost`.
      type: object
      additionalProperties: false
      properties:
        name:
          description: a label; names the zip download
          type: string
          maxLength: 127
          pattern: '^[^\u0000-\u001f\u007f]*$'
        exemplar:
          description: asset id of the painted lit sphere (multipart also an uploaded part's file name)
          allOf:
            - $ref: '#/components/schemas/AssetRef'
        exemplar_normals:
          description: |
            asset id of the exemplar's own normal map (a paint-over of a
            character, a matcap of another shape), PNG or OpenEXR, of the
            exemplar's size; absent: the exemplar is a lit sphere
          allOf:
            - $ref: '#/components/schemas/AssetRef'
        exemplar_guide:
          $ref: '#/components/schemas/ExemplarGuide'
        normals:
          description: one normal map (a rotation job) or one per frame (a sequence)
          allOf:
            - $ref: '#/components/schemas/AssetRefs'
        flip_y:
          description: true for DirectX-style maps (the same as guide.y down)
          type: boolean
        frames:
          description: number of frames (a sequence defaults to its number of maps; at most the daemon's max_frames)
          type: integer
          minimum: 1
          maximum: 100000
        fps:
          description: playback rate
          type: number
          minimum: 0.1
          maximum: 240
        shot:
          $ref: '#/components/schemas/Shot'
        guide:
          $ref: '#/components/schemas/Guide'
        mode:
          $ref: '#/components/schemas/ModeName'
        lighting:
          $ref: '#/components/schemas/Lighting'
        params:
          $ref: '#/components/schemas/Params'
        edits:
          $ref: '#/components/schemas/Edits'
        layers:
          description: the layers to write (default the mode's final)
          type: array
          minItems: 1
          uniqueItems: true
          items:
            $ref: '#/components/schemas/LayerName'
        output:
          $ref: '#/components/schemas/Output'
        webhook:
          description: |
            the daemon's only (litblit render refuses it): a URL, http or
            https, whose host is one of the daemon's `webhook_hosts`, that
            is POSTed the job's status document when it ends (see
            `webhooks`)
          type: string
          maxLength: 2047
        webhook_events:
          description: what is delivered (with `webhook`; default the three end states)
          type: array
          minItems: 1
          uniqueItems: true
          items:
            $ref: '#/components/schemas/WebhookEvent'
    AssetRef:
      type: string
      minLength: 1
    AssetRefs:
      oneOf:
        - $ref: '#/components/schemas/AssetRef'
        - type: array
          minItems: 1
          maxItems: 100000
          items:
            $ref: '#/components/schemas/AssetRef'
    Angle:
      type: number
      minimum: -360
      maximum: 360
    AngleRange:
      description: '[start, end] in degrees, or one number for a constant angle'
      oneOf:
        - $ref: '#/components/schemas/Angle'
        - $ref: '#/components/schemas/AnglePair'
    AnglePair:
      description: '[start, end] in degrees'
      type: array
      prefixItems:
        - $ref: '#/components/schemas/Angle'
        - $ref: '#/components/schemas/Angle'
      minItems: 2
      maxItems: 2
    Matrix4:
      description: a 4×4 camera-to-world matrix as 4 rows of 4 numbers
      type: array
      minItems: 4
      maxItems: 4
      items:
        type: array
        minItems: 4
        maxItems: 4
        items:
          type: number
          minimum: -1000000000
          maximum: 1000000000
    Guide:
      description: the maps' conventions
      type: object
      additionalProperties: false
      properties:
        space:
          description: view (the camera's), or world (needs camera)
          type: string
          enum: [view, world]
        camera:
          description: one matrix, or one per map
          oneOf:
            - $ref: '#/components/schemas/Matrix4'
            - type: array
              minItems: 1
              maxItems: 100000
              items:
                $ref: '#/components/schemas/Matrix4'
        y:
          description: direction of +y in the map (up, OpenGL; down, DirectX)
          type: string
          enum: [up, down]
        z:
          description: direction of +z in the map
          type: string
          enum: [toward, away]
        encoding:
          description: 'auto: float EXR signed, PNG packed'
          type: string
          enum: [auto, packed, signed]
        alpha:
          description: |
            the maps' colour against their alpha: straight, or premultiplied
            (alpha times the normal's colour, divided by alpha again when
            decoded); auto: premultiplied when the antialiased fringe
            (alpha 0.35 to 0.85) decodes to unit normals divided by alpha for
            at least half of its pixels and twice as many as undivided
          type: string
          enum: [auto, straight, premultiplied]
        layer:
          description: 'an EXR layer prefix such as ViewLayer.Normal; "": the first of *.Normal, Normal, N, then R,G,B'
          type: string
          maxLength: 127
          pattern: '^[^\u0000-\u001f\u007f]*$'
        projection:
          type: string
          enum: [orthographic, perspective]
        fov:
          description: horizontal field of view in degrees, for perspective (0 = not given)
          type: number
          minimum: 0
          maximum: 179
        position:
          description: position passes, one per map
          allOf:
            - $ref: '#/components/schemas/AssetRefs'
        position_space:
          description: |
            what the position passes hold: world (world-space positions,
            which slide over a figure that moves), rest (undeformed
            coordinates, the same surface point in every frame) or uv
            (u, v, 0); only with position; the job's spec holds it only
            when it is not world
          type: string
          enum: [world, rest, uv]
    ExemplarGuide:
      description: |
        how exemplar_normals encodes its normals: the meanings and values
        of guide's keys of the same names (no projection: orthographic);
        only with exemplar_normals
      type: object
      additionalProperties: false
      properties:
        space:
          description: view, or world (needs camera)
          type: string
          enum: [view, world]
        camera:
          $ref: '#/components/schemas/Matrix4'
        y:
          type: string
          enum: [up, down]
        z:
          type: string
          enum: [toward, away]
        encoding:
          type: string
          enum: [auto, packed, signed]
        alpha:
          type: string
          enum: [auto, straight, premultiplied]
        layer:
          type: string
          maxLength: 127
          pattern: '^[^\u0000-\u001f\u007f]*$'
    Shot:
      description: |
        A chunk of a shot: the job's frames are frames first ..
        first + frames - 1 of a shot of `frames` (0-based, the numbers
        the keyframes use); the light sweep and the keyframes are the
        shot's, so a chunk renders the same bytes as those frames of the
        whole shot's job. frames 0: the job is the whole shot (first must
        then be 0); first + the job's frames must not pass the shot's end.
      type: object
      additionalProperties: false
      properties:
        first:
          type: integer
          minimum: 0
          maximum: 99999
        frames:
          type: integer
          minimum: 0
          maximum: 100000
    Lighting:
      type: object
      additionalProperties: false
      properties:
        theta:
          description: rotation about x (tilts the light up and down)
          allOf:
            - $ref: '#/components/schemas/AngleRange'
        phi:
          description: rotation about y (swings the light sideways)
          allOf:
            - $ref: '#/components/schemas/AngleRange'
        keyframes:
          type: array
          minItems: 1
          maxItems: 1024
          items:
            type: object
            required: [frame, theta, phi]
            additionalProperties: false
            properties:
              frame:
                type: integer
                minimum: 0
              theta:
                $ref: '#/components/schemas/Angle'
              phi:
                $ref: '#/components/schemas/Angle'
        interpolation:
          type: string
          enum: [spline, linear]
      not:
        description: either theta/phi or keyframes
        anyOf:
          - required: [keyframes, theta]
          - required: [keyframes, phi]
    Params:
      type: object
      additionalProperties: false
      properties:
        sigma:
          type: number
          minimum: 0
          maximum: 1
        k:
          description: at most the daemon's max_k
          type: integer
          minimum: 1
          maximum: 4096
        wp:
          type: number
          minimum: 0
          maximum: 1000
        alpha:
          type: number
          minimum: 0
          maximum: 64
        anchor_grid:
          type: number
          minimum: 0
          maximum: 1
        seed:
          type: integer
          minimum: 0
          maximum: 9007199254740992
        threshold:
          type: number
          minimum: 0
          maximum: 765
        blend_radius:
          type: integer
          minimum: 0
          maximum: 8
        sampling:
          type: string
          enum: [nearest, bilinear]
    LocalEdit:
      type: object
      required: [x, y, radius, strength]
      additionalProperties: false
      properties:
        x:
          type: number
          minimum: -1
          maximum: 2
        y:
          type: number
          minimum: -1
          maximum: 2
        radius:
          type: number
          exclusiveMinimum: 0
          maximum: 4
        strength:
          type: number
          minimum: -16
          maximum: 16
        dir:
          description: '[dx, dy, dz], not all zero (default [0, 0, 1], towards the viewer)'
          type: array
          minItems: 3
          maxItems: 3
          items:
            type: number
          not:
            const: [0, 0, 0]
    Edits:
      type: object
      additionalProperties: false
      properties:
        local:
          type: array
          maxItems: 64
          items:
            $ref: '#/components/schemas/LocalEdit'
        posterize:
          type: integer
          minimum: 0
          maximum: 256
        smooth:
          type: number
          minimum: 0
          maximum: 1
    Output:
      type: object
      additionalProperties: false
      properties:
        bit_depth:
          type: integer
          enum: [8, 16]
        compression:
          type: integer
          minimum: 0
          maximum: 9
    JobSpec:
      description: |
        The job as the daemon renders it, every default filled in (the
        document `litblit render --dump-job` prints).
      allOf:
        - $ref: '#/components/schemas/JobDocument'
      required: [name, exemplar, normals, guide, mode, frames, fps, shot, lighting, params, edits, layers, output]
      properties:
        flip_y: false
        shot:
          allOf:
            - $ref: '#/components/schemas/Shot'
          required: [first, frames]
        guide:
          allOf:
            - $ref: '#/components/schemas/Guide'
          required: [space, y, z, encoding, alpha, projection, fov, layer]
        exemplar_guide:
          description: present exactly when exemplar_normals is
          allOf:
            - $ref: '#/components/schemas/ExemplarGuide'
          required: [space, y, z, encoding, alpha, layer]
        lighting:
          allOf:
            - $ref: '#/components/schemas/Lighting'
          required: [interpolation]
          oneOf:
            - required: [theta, phi]
              properties:
                theta:
                  $ref: '#/components/schemas/AnglePair'
                phi:
                  $ref: '#/components/schemas/AnglePair'
                keyframes: false
            - required: [keyframes]
              properties:
                keyframes:
                  type: array
                theta: false
                phi: false
        params:
          allOf:
            - $ref: '#/components/schemas/Params'
          required: [sigma, k, wp, alpha, anchor_grid, seed, threshold, blend_radius, sampling]
        edits:
          allOf:
            - $ref: '#/components/schemas/Edits'
          required: [local, posterize, smooth]
          properties:
            local:
              type: array
              items:
                allOf:
                  - $ref: '#/components/schemas/LocalEdit'
                required: [dir]
        output:
          allOf:
            - $ref: '#/components/schemas/Output'
          required: [bit_depth, compression]
    # ---- events (GET /api/v1/jobs/{id}/events, x-events) ----
    ProgressEvent:
      type: object
      required: [done, total]
      additionalProperties: false
      properties:
        done:
          type: integer
          minimum: 0
        total:
          type: integer
          minimum: 1
    FrameEvent:
      description: a frame whose layers are all on disk
      type: object
      required: [index, url]
      additionalProperties: false
      properties:
        index:
          type: integer
          minimum: 0
        url:
          $ref: '#/components/schemas/FrameUrl'
    DoneEvent:
      description: the last event
      type: object
      required: [status, error, warnings]
      additionalProperties: false
      properties:
        status:
          type: string
          enum: [succeeded, failed, canceled]
        error:
          type: [string, 'null']
        warnings:
          $ref: '#/components/schemas/Warnings'

    # ---- the service description ----
    Info:
      type: object
      required: [version, limits, defaults, choices, local, mode_layers, input_types, auth, backend, animation_formats]
      additionalProperties: false
      properties:
        version:
          description: the package version
          type: string
          minLength: 1
        limits:
          type: object
          required: [max_upload_bytes, max_pixels, max_frames, max_k, max_queued_jobs, max_connections, request_timeout, job_ttl]
          additionalProperties: false
          properties:
            max_upload_bytes:
              type: integer
              minimum: 1
            max_pixels:
              type: integer
              minimum: 1
            max_frames:
              type: integer
              minimum: 1
            max_k:
              type: integer
              minimum: 1
            max_queued_jobs:
              type: integer
              minimum: 1
            max_connections:
              type: integer
              minimum: 1
            request_timeout:
              description: seconds (0 = none)
              type: integer
              minimum: 0
            job_ttl:
              description: seconds a finished job is kept
              type: integer
              minimum: 1
        defaults:
          description: |
            every number of the job document (the table litblit(1) and the
            CLI use), by its path; frames and params.k show the daemon's
            own maxima
          type: object
          required:
            - frames
            - fps
            - shot.first
            - shot.frames
            - lighting.theta[0]
            - lighting.theta[1]
            - lighting.phi[0]
            - lighting.phi[1]
            - params.sigma
            - params.k
            - params.wp
            - params.alpha
            - params.anchor_grid
            - params.seed
            - params.threshold
            - params.blend_radius
            - edits.posterize
            - edits.smooth
            - output.bit_depth
            - output.compression
            - guide.fov
          propertyNames:
            pattern: '^[a-z_]+(\.[a-z_]+)?(\[[01]\])?$'
          additionalProperties:
            $ref: '#/components/schemas/ParamDef'
        choices:
          description: |
            every named choice of the job document, by its path (the table
            the CLI and litblit(1) use): a choice is one of its values, a
            set (layers) a non-empty list of them, none twice
          type: object
          required: [guide.space, guide.y, guide.z, guide.encoding, guide.alpha, exemplar_guide.space, exemplar_guide.y, exemplar_guide.z, exemplar_guide.encoding, exemplar_guide.alpha, guide.projection, guide.position_space, mode, params.sampling, lighting.interpolation, layers]
          additionalProperties:
            type: object
            required: [values, default, set, flag, help]
            additionalProperties: false
            properties:
              values:
                description: the values, the first the default
                type: array
                minItems: 2
                items:
                  type: string
              default:
                description: the first value; for a set, a list of it alone
                type: [string, array]
                items:
                  type: string
              set:
                description: 'true: the field is a list of values (a JSON array; a comma list on the command line)'
                type: boolean
              flag:
                description: the litblit render flag
                type: string
              help:
                type: string
        local:
          description: the numbers of a local edit (edits.local[i])
          type: object
          required: [x, y, radius, strength]
          additionalProperties: false
          properties:
            x:
              $ref: '#/components/schemas/LocalDef'
            y:
              $ref: '#/components/schemas/LocalDef'
            radius:
              allOf:
                - $ref: '#/components/schemas/LocalDef'
              required: [default]
            strength:
              allOf:
                - $ref: '#/components/schemas/LocalDef'
              required: [default]
        mode_layers:
          description: the layers each mode can render
          type: object
          required: [multilayer, litsphere, styleblit]
          additionalProperties: false
          properties:
            multilayer:
              $ref: '#/components/schemas/LayerList'
            litsphere:
              $ref: '#/components/schemas/LayerList'
            styleblit:
              $ref: '#/components/schemas/LayerList'
        input_types:
          type: array
          items:
            type: string
            enum: [image/png, image/x-exr]
        auth:
          description: whether the daemon needs a bearer token
          type: boolean
        backend:
          description: 'local: the daemon''s worker threads; slurm: one Slurm job array per job'
          type: string
          enum: [local, slurm]
        animation_formats:
          description: the formats of `GET /api/v1/jobs/{id}/animation.{format}`
          type: array
          items:
            type: string
            enum: [webp, mp4, webm, gif]
    LayerList:
      type: array
      minItems: 1
      uniqueItems: true
      items:
        $ref: '#/components/schemas/LayerName'
    ParamDef:
      type: object
      required: [default, min, max, type, help]
      additionalProperties: false
      properties:
        default:
          type: number
        min:
          type: number
        max:
          type: number
        type:
          type: string
          enum: [int, seed, double]
        help:
          type: string
        flag:
          description: the litblit render flag (absent for the lighting angles)
          type: string
    LocalDef:
      type: object
      required: [min, max, open_min, help]
      additionalProperties: false
      properties:
        min:
          type: number
        max:
          type: number
        open_min:
          description: the minimum itself is refused
          type: boolean
        help:
          type: string
        default:
          description: the value the browser form starts a new spot with
          type: number
