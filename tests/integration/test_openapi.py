#!/usr/bin/env python3
"""The API's contract (issue 15): doc/openapi.yaml, served as JSON at
GET /api/v1/openapi.json, against the real daemon on loopback.

1. The document itself: the daemon serves it without a token, with an ETag
   (If-None-Match gives 304; HEAD the headers); it validates against the
   OpenAPI 3.1 JSON Schema (oas-3.1-schema.json beside this file, the
   OpenAPI Initiative's schema of 2022-10-07), every Schema Object in it
   against JSON Schema 2020-12, every $ref resolves, every path template's
   parameters are declared; it has exactly the routes of
   src/server/api/routes.c (public ones with `security: []`), an ErrorCode
   enum with exactly the error codes the daemon's sources answer, and the
   job document's numbers and choices of GET /api/v1/info (defaults,
   ranges, enums).
2. Real answers: assets, JSON and multipart jobs, status, list, events,
   frames, the zip, cancel, delete, info, metrics, the probes, the form, and
   the errors (400, 401 and 429 with tokens on, 403, 404, 405, 413, 415,
   421, 422, 429 too_many_streams): each status must be declared for its
   path and method (a 405 against MethodNotAllowed, its Allow header naming
   the path's methods in the document), its Content-Type one the document
   lists, its JSON body (and each event's data) valid against the declared
   schema, and every header the document marks required present and valid.

The validator is jsonschema (Debian's python3-jsonschema, 4.10 on Debian
12, draft 2020-12; scripts/run check installs it). Without it the test
fails: it does not skip. When the python3 running it lacks the module and
/usr/bin/python3 is another interpreter, it runs itself again under that one.
"""

import json
import os
import re
import sys

sys.dont_write_bytecode = True
HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)

try:
    import jsonschema
    from jsonschema import Draft202012Validator
except ImportError:
    debian = "/usr/bin/python3"
    if (os.access(debian, os.X_OK) and not os.environ.get("LB_OPENAPI_REEXEC")
            and os.path.realpath(sys.executable) != os.path.realpath(debian)):
        os.environ["LB_OPENAPI_REEXEC"] = "1"
        os.execv(debian, [debian] + sys.argv)
    print("not ok - the JSON Schema validator: python3 has no jsonschema "
          "module (install python3-jsonschema; scripts/run check does)")
    print("0 passed, 1 failed")
    sys.exit(1)

import lbtest as lt  # noqa: E402

R = lt.Report()
TOP = os.environ.get("top_srcdir") or os.path.normpath(os.path.join(HERE, "..", ".."))
METHODS = ("get", "put", "post", "delete", "options", "head", "patch", "trace")


def version_of(mod):
    try:
        from importlib.metadata import version
        return version(mod)
    except Exception:  # noqa: BLE001 - only for the log
        return getattr(jsonschema, "__version__", "?")


# --- the document --------------------------------------------------------

class Contract:
    """The OpenAPI document and the checks of one answer against it."""

    def __init__(self, doc):
        self.doc = doc
        self.components = doc.get("components", {})
        self._validators = {}
        # concrete paths match before templated ones (OpenAPI 3.1, Paths)
        self.routes = []
        for key in doc.get("paths", {}):
            rx = "".join("[^/]+" if part.startswith("{") else re.escape(part)
                         for part in re.split(r"(\{[^}]+\})", key))
            self.routes.append(("{" in key, -len(key), key,
                                re.compile("^" + rx + "$")))
        self.routes.sort()

    def pointer(self, ref):
        if not ref.startswith("#/"):
            raise KeyError("not a local reference: " + ref)
        node = self.doc
        for part in ref[2:].split("/"):
            part = part.replace("~1", "/").replace("~0", "~")
            node = node[int(part)] if isinstance(node, list) else node[part]
        return node

    def deref(self, node):
        """An OpenAPI object behind any chain of $ref."""
        seen = 0
        while isinstance(node, dict) and "$ref" in node:
            node = self.pointer(node["$ref"])
            seen += 1
            if seen > 32:
                raise KeyError("a $ref loop")
        return node

    def path_key(self, path):
        for _, _, key, rx in self.routes:
            if rx.match(path):
                return key
        return None

    def validator(self, schema):
        """A draft 2020-12 validator of `schema`, whose references into
        #/components resolve inside the document."""
        k = json.dumps(schema, sort_keys=True)
        if k not in self._validators:
            root = {"$schema": "https://json-schema.org/draft/2020-12/schema",
                    "allOf": [schema], "components": self.components}
            self._validators[k] = Draft202012Validator(root)
        return self._validators[k]

    def errors(self, schema, value):
        """Every way value fails schema, as short texts ([] when valid)."""
        errs = sorted(self.validator(schema).iter_errors(value),
                      key=lambda e: list(e.absolute_path))
        out = []
        for e in errs[:4]:
            where = "/".join(str(p) for p in e.absolute_path) or "(root)"
            # the deepest cause says more than "is not valid under oneOf"
            ctx = sorted(e.context or [], key=lambda c: -len(c.absolute_path))
            msg = (ctx[0].message if ctx else e.message)[:240]
            out.append("%s: %s" % (where, msg))
        return out

    def methods(self, key):
        item = self.doc["paths"][key]
        ms = {m.upper() for m in item if m in METHODS}
        if "GET" in ms:
            ms.add("HEAD")
        return ms


def media_of(resp):
    return (resp.header("Content-Type") or "").strip()


def pick_media(content, ctype):
    """The declared media type that names ctype: the same text, else the
    same type before its parameters, else a wildcard."""
    base = ctype.split(";")[0].strip().lower()
    for key in content:
        if key.lower().replace(" ", "") == ctype.lower().replace(" ", ""):
            return key
    for key in content:
        if key.split(";")[0].strip().lower() == base:
            return key
    for key in content:
        k = key.split(";")[0].strip()
        if k == "*/*" or (k.endswith("/*") and base.startswith(k[:-1])):
            return key
    return None


def header_value(schema, text):
    """A header's text as the JSON value its schema describes."""
    t = schema.get("type")
    if t == "integer" and re.fullmatch(r"-?[0-9]+", text):
        return int(text)
    return text


def check_answer(C, what, method, path, resp, want=None):
    """Check one real answer against the document; one report line. `path`
    may carry a query. `want`: the statuses this case expects (a status
    outside them fails too, declared or not). Returns the parsed JSON body
    (or None)."""
    problems = []
    bare = path.split("?")[0]
    key = C.path_key(bare)
    status = str(resp.status)
    op = C.doc["paths"].get(key, {}).get(method.lower()) if key else None
    if op is None and method == "HEAD" and key:
        op = C.doc["paths"][key].get("get")
    if want is not None and resp.status not in want:
        problems.append("status %d, wanted %s" % (resp.status, want))
    if key is None:
        # a path the document does not have: the router's 404, or with
        # tokens on the 401 that comes before routing
        decl = C.components["responses"].get(
            {"404": "NotFound", "401": "Unauthorized"}.get(status, ""))
        if decl is None:
            problems.append("%s is no path of the document, and the answer "
                            "is %s, not 404 (or 401)" % (bare, status))
    elif op is None:
        decl = C.components["responses"]["MethodNotAllowed"] \
            if status == "405" else None
        if decl is None:
            problems.append("%s %s is no operation of the document, and the "
                            "answer is %s, not 405" % (method, key, status))
        else:
            allow = {m.strip() for m in (resp.header("Allow") or "").split(",")
                     if m.strip()}
            if allow != C.methods(key):
                problems.append("Allow: %s, but the document's %s takes %s"
                                % (resp.header("Allow"), key,
                                   ", ".join(sorted(C.methods(key)))))
    else:
        decl = op["responses"].get(status)
        if decl is None:
            problems.append("status %s is not declared for %s %s (it declares %s)"
                            % (status, method, key, ", ".join(op["responses"])))
    body = None
    if decl is not None:
        decl = C.deref(decl)
        for name, h in (decl.get("headers") or {}).items():
            h = C.deref(h)
            val = resp.header(name)
            if val is None:
                if h.get("required"):
                    problems.append("required header %s is missing" % name)
                continue
            if "schema" in h:
                for e in C.errors(h["schema"], header_value(h["schema"], val)):
                    problems.append("header %s: %r: %s" % (name, val, e))
        content = decl.get("content") or {}
        empty = method == "HEAD" or resp.status in (204, 304)
        if not content:
            if resp.body and not empty:
                problems.append("a body where the document declares none")
        else:
            mt = pick_media(content, media_of(resp))
            if mt is None:
                problems.append("Content-Type %r is none of %s"
                                % (media_of(resp), ", ".join(content)))
            elif not empty and mt.split(";")[0].strip() == "application/json":
                try:
                    body = json.loads(resp.body.decode("utf-8"))
                except (ValueError, UnicodeDecodeError) as e:
                    problems.append("the body is not JSON: %s" % e)
                else:
                    schema = content[mt].get("schema", {})
                    for e in C.errors(schema, body):
                        problems.append("body: " + e)
            elif not empty and mt == "image/png" and resp.body[:8] != lt.PNG_SIG:
                problems.append("image/png that is no PNG")
    if problems:
        R.fail("%s: %s %s -> %s" % (what, method, path, status),
               "; ".join(problems) + " | %r" % resp)
    else:
        R.ok("%s: %s %s -> %s, as the document says" % (what, method, path, status))
    return body


def call(C, d, what, method, path, want=None, **kw):
    r = d.request(method, path, **kw)
    body = check_answer(C, what, method, path, r, want)
    return r, body


# --- the document's own checks -------------------------------------------

def walk(node, path=""):
    """Every (pointer, node) of a JSON tree."""
    yield path, node
    if isinstance(node, dict):
        for k, v in node.items():
            yield from walk(v, path + "/" + k.replace("~", "~0").replace("/", "~1"))
    elif isinstance(node, list):
        for i, v in enumerate(node):
            yield from walk(v, "%s/%d" % (path, i))


def schema_objects(C):
    """(pointer, Schema Object) of every schema the document declares."""
    doc = C.doc
    for name, s in doc["components"].get("schemas", {}).items():
        yield "#/components/schemas/" + name, s
    for ptr, node in walk(doc):
        if ptr.startswith("/components/schemas"):
            continue
        if isinstance(node, dict) and isinstance(node.get("schema"), (dict, bool)):
            yield "#" + ptr + "/schema", node["schema"]
        if isinstance(node, dict) and isinstance(node.get("x-events"), dict):
            for ev, s in node["x-events"].items():
                yield "#%s/x-events/%s" % (ptr, ev), s


def check_document(C):
    doc = C.doc
    with open(os.path.join(HERE, "oas-3.1-schema.json")) as f:
        meta = json.load(f)
    errs = sorted(Draft202012Validator(meta).iter_errors(doc),
                  key=lambda e: list(e.absolute_path))
    R.check(not errs, "the document is valid against the OpenAPI 3.1 schema "
            "(%s)" % meta.get("$id"),
            "; ".join("%s: %s" % ("/".join(map(str, e.absolute_path)),
                                  e.message[:200]) for e in errs[:5]))
    R.check(str(doc.get("openapi", "")).startswith("3.1."),
            "openapi is 3.1.x", doc.get("openapi"))

    bad = []
    for ptr, s in schema_objects(C):
        try:
            Draft202012Validator.check_schema(s)
        except jsonschema.exceptions.SchemaError as e:
            bad.append("%s: %s" % (ptr, e.message[:160]))
    R.check(not bad, "every Schema Object is valid JSON Schema 2020-12",
            "; ".join(bad[:5]))

    dangling = []
    for ptr, node in walk(doc):
        if isinstance(node, dict) and isinstance(node.get("$ref"), str):
            try:
                C.pointer(node["$ref"])
            except (KeyError, IndexError, ValueError) as e:
                dangling.append("%s: %s (%s)" % (ptr, node["$ref"], e))
    R.check(not dangling, "every $ref resolves", "; ".join(dangling[:5]))

    # a $ref beside other keywords is allOf: [{$ref}] (generated types keep
    # them: openapi-typescript reads a $ref alone and drops its siblings)
    siblings = ["%s: %s" % (ptr, ", ".join(sorted(set(node) - {"$ref"})))
                for ptr, node in walk(doc)
                if isinstance(node, dict) and isinstance(node.get("$ref"), str)
                and len(node) > 1]
    R.check(not siblings, "no $ref has siblings (they are allOf: [{$ref}])",
            "; ".join(siblings[:5]))

    ids, unparam = [], []
    for key, item in doc["paths"].items():
        names = set(re.findall(r"\{([^}]+)\}", key))
        common = [C.deref(p) for p in item.get("parameters", [])]
        for m in METHODS:
            if m not in item:
                continue
            op = item[m]
            ids.append(op.get("operationId"))
            ps = common + [C.deref(p) for p in op.get("parameters", [])]
            declared = {p["name"] for p in ps if p.get("in") == "path"}
            if declared != names:
                unparam.append("%s %s: template %s, path parameters %s"
                               % (m, key, sorted(names), sorted(declared)))
            if not op.get("responses"):
                unparam.append("%s %s: no responses" % (m, key))
    R.check(not unparam, "every path template's parameters are declared",
            "; ".join(unparam))
    R.check(None not in ids and len(ids) == len(set(ids)),
            "every operation has its own operationId", ids)

    # the route table: every route an operation, every operation a route
    with open(os.path.join(TOP, "src/server/api/routes.c")) as f:
        text = f.read()
    routes = set()
    for m in re.finditer(r"\{\s*\.method\s*=\s*\"([A-Z]+)\",\s*\.pattern\s*=\s*"
                         r"\"([^\"]+)\"([^}]*)\}", text):
        routes.add((m.group(1), m.group(2),
                    bool(re.search(r"\.public\s*=\s*1", m.group(3)))))
    ops = set()
    for key, item in doc["paths"].items():
        for m in METHODS:
            if m in item:
                sec = item[m].get("security", doc.get("security"))
                ops.add((m.upper(), key, sec == []))
    R.check(len(routes) >= 15 and routes == ops,
            "the document's operations are routes.c's %d routes, public ones "
            "with security: []" % len(routes),
            "only in routes.c: %s; only in the document: %s"
            % (sorted(routes - ops), sorted(ops - routes)))

    # the error codes: every one the sources answer, and no other
    codes = set()
    for folder, _, files in os.walk(os.path.join(TOP, "src/server")):
        for name in files:
            if not name.endswith(".c"):
                continue
            with open(os.path.join(folder, name)) as f:
                src = re.sub(r"/\*.*?\*/", " ", f.read(), flags=re.S)
            for rx in (r"lbd_reply_error\(\s*\w+\s*,[^,]+,\s*([^,]+?),",
                       r"lbd_reply_error_hdrs\(\s*\w+\s*,[^,]+,[^,]+,"
                       r"\s*([^,]+?),",
                       r"\*code\s*=\s*(\"[a-z_]+\")",
                       r"\"code\",\s*(\"[a-z_]+\")",
                       r"lbd_http_error_doc\(\s*(\"[a-z_]+\")",
                       r"case \d+: return (\"[a-z_]+\")",
                       r"default: return [^;]*",
                       r"\{ LB_E\w+, \d+, (\"[a-z_]+\") \}"):
                for m in re.finditer(rx, src, re.S):
                    codes.update(re.findall(r"\"([a-z_]+)\"", m.group(0)
                                            if m.lastindex is None
                                            else m.group(1)))
    enum = set(C.components["schemas"]["ErrorCode"]["enum"])
    R.check(len(codes) > 25 and codes == enum,
            "ErrorCode lists the %d error codes src/server answers with"
            % len(codes),
            "in the sources only: %s; in the document only: %s"
            % (sorted(codes - enum), sorted(enum - codes)))


ANNOTATIONS = {"description", "default", "title", "examples"}


def schema_deref(C, node):
    """A Schema Object behind any chain of $ref and of allOf: [{$ref}]
    beside nothing but annotations (how the document writes a reference
    with a description, so that generated types keep it)."""
    for _ in range(32):
        node = C.deref(node)
        one = node.get("allOf") if isinstance(node, dict) else None
        if not (isinstance(one, list) and len(one) == 1
                and set(node) - ANNOTATIONS == {"allOf"}):
            return node
        node = one[0]
    raise KeyError("an allOf loop")


def job_leaf(C, path):
    """The Schema Object of a job document number ("params.k",
    "lighting.theta[0]") in JobDocument: its properties followed through
    $ref (and allOf of one $ref), a oneOf taken by its number branch."""
    node = C.components["schemas"]["JobDocument"]
    for part in re.sub(r"\[\d+\]$", "", path).split("."):
        node = schema_deref(C, node)["properties"][part]
    node = schema_deref(C, node)
    for alt in node.get("oneOf", []):
        alt = schema_deref(C, alt)
        if alt.get("type") in ("number", "integer"):
            return alt
    return node


def check_info_tables(C, info):
    """The job document's schema against the daemon's own tables."""
    R.check(C.doc["info"]["version"] == info["version"],
            "info.version is the daemon's version (%s)" % info["version"],
            C.doc["info"]["version"])
    Info = C.components["schemas"]["Info"]["properties"]
    want = set(Info["defaults"]["required"])
    R.check(set(info["defaults"]) == want,
            "Info.defaults requires exactly the numbers of the daemon's table",
            "daemon only: %s; document only: %s"
            % (sorted(set(info["defaults"]) - want),
               sorted(want - set(info["defaults"]))))
    R.check(set(info["choices"]) == set(Info["choices"]["required"]),
            "Info.choices requires exactly the daemon's choices",
            sorted(set(info["choices"]) ^ set(Info["choices"]["required"])))
    bad = []
    for key, d in info["defaults"].items():
        try:
            s = job_leaf(C, key)
        except KeyError as e:
            bad.append("%s: not in JobDocument (%s)" % (key, e))
            continue
        want_t = "number" if d["type"] == "double" else "integer"
        if s.get("type") != want_t:
            bad.append("%s: type %s, the table says %s" % (key, s.get("type"), d["type"]))
        lo = s.get("minimum", s.get("exclusiveMinimum"))
        hi = s.get("maximum")
        if "enum" in s:
            lo, hi = min(s["enum"]), max(s["enum"])
        # frames and params.k show the daemon's maxima, at most the table's
        if lo != d["min"] or (hi != d["max"] and not (
                key in ("frames", "params.k") and hi is not None and d["max"] <= hi)):
            bad.append("%s: %s..%s in the document, %s..%s in the daemon"
                       % (key, lo, hi, d["min"], d["max"]))
    for key, ch in info["choices"].items():
        try:
            s = job_leaf(C, key)
        except KeyError as e:
            bad.append("%s: not in JobDocument (%s)" % (key, e))
            continue
        if ch["set"]:   # a set: an array of the values, none twice
            if s.get("type") != "array" or not s.get("uniqueItems"):
                bad.append("%s: not an array of unique values in the document"
                           % key)
            s = schema_deref(C, s.get("items", {}))
            if ch["default"] != ch["values"][:1]:
                bad.append("%s: default %s, not its first value alone"
                           % (key, ch["default"]))
        elif ch["default"] != ch["values"][0]:
            bad.append("%s: default %s, not its first value"
                       % (key, ch["default"]))
        if s.get("enum") != ch["values"]:
            bad.append("%s: %s in the document, %s in the daemon"
                       % (key, s.get("enum"), ch["values"]))
    for key, d in info["local"].items():
        s = C.deref(C.components["schemas"]["LocalEdit"]["properties"][key])
        lo = s.get("exclusiveMinimum" if d["open_min"] else "minimum")
        if lo != d["min"] or s.get("maximum") != d["max"]:
            bad.append("edits.local[].%s: %s..%s, the daemon %s..%s"
                       % (key, lo, s.get("maximum"), d["min"], d["max"]))
    # the names the rest of the API uses are the table's too
    sch = C.components["schemas"]
    for name, key in (("ModeName", "mode"), ("LayerName", "layers")):
        values = info["choices"].get(key, {}).get("values")
        if sch[name]["enum"] != values:
            bad.append("%s: %s, the daemon %s" % (name, sch[name]["enum"], values))
    for gone in ("modes", "samplings", "interpolations", "layers"):
        if gone in info:
            bad.append("info.%s: a second list beside info.choices" % gone)
    R.check(not bad, "JobDocument's numbers, ranges and choices are the "
            "daemon's (GET /api/v1/info)", "; ".join(bad))


# --- the cases ------------------------------------------------------------

def events(C, d, what, path, headers=None):
    """Read an event stream; check its answer and each event against
    x-events."""
    r, evs, _ = lt.sse_read(d, path, headers=headers, timeout=60)
    if r.status != 200:
        return check_answer(C, what, "GET", path, r, (200,))
    check_answer(C, what, "GET", path, r, (200,))
    op = C.doc["paths"][C.path_key(path.split("?")[0])]["get"]
    xev = op["responses"]["200"]["content"]["text/event-stream"]["x-events"]
    problems, last = [], 0
    for e in evs:
        if e["event"] not in xev:
            problems.append("event %r is not in x-events" % e["event"])
            continue
        for err in C.errors(xev[e["event"]], e["data"]):
            problems.append("%s %s: %s" % (e["event"], e["id"], err))
        if not (e["id"] or "").isdigit() or int(e["id"]) <= last:
            problems.append("event id %r after %d" % (e["id"], last))
        else:
            last = int(e["id"])
    R.check(evs and evs[-1]["event"] == "done" and not problems,
            "%s: %d events, each valid against its x-events schema, the last "
            "one done" % (what, len(evs)), "; ".join(problems[:5]) or evs[-3:])
    return evs


def document(d):
    r = d.request("GET", "/api/v1/openapi.json")
    if r.status != 200:
        raise lt.DaemonError("GET /api/v1/openapi.json: %r" % r)
    C = Contract(r.json())
    check_answer(C, "the document", "GET", "/api/v1/openapi.json", r, (200,))
    etag = r.header("ETag")
    call(C, d, "the document, revalidated", "GET", "/api/v1/openapi.json",
         (304,), headers={"If-None-Match": etag})
    h = d.request("HEAD", "/api/v1/openapi.json")
    check_answer(C, "the document's HEAD", "HEAD", "/api/v1/openapi.json", h,
                 (200,))
    R.check(h.body == b"" and h.header("ETag") == etag and
            h.header("Content-Length") == str(len(r.body)),
            "HEAD: no body, the same ETag and length", h)
    return C


def operations(C, d):
    call(C, d, "liveness", "GET", "/healthz", (200,))
    call(C, d, "readiness", "GET", "/readyz", (200,))
    call(C, d, "metrics", "GET", "/metrics", (200,))
    _, info = call(C, d, "info", "GET", "/api/v1/info", (200,))
    r, _ = call(C, d, "the form", "GET", "/", (200,))
    call(C, d, "the form, revalidated", "GET", "/", (304,),
         headers={"If-None-Match": r.header("ETag") or ""})
    call(C, d, "a form file", "GET", "/index.html", (200,))
    call(C, d, "no such form file", "GET", "/no-such-file.css", (404,))
    call(C, d, "an unknown path", "GET", "/api/v1/no-such-thing", (404,))
    for m, p in (("PUT", "/api/v1/jobs"), ("DELETE", "/api/v1/info"),
                 ("POST", "/healthz"), ("GET", "/api/v1/jobs/%s/cancel" % ("0" * 32)),
                 ("POST", "/api/v1/openapi.json")):
        call(C, d, "a wrong method", m, p, (405,))
    call(C, d, "a rebound Host", "GET", "/api/v1/jobs", (421,),
         headers={"Host": "evil.example"})
    return info


def required_of(C, node):
    """The keys a Schema Object requires, through $ref and allOf."""
    node = C.deref(node)
    req = set(node.get("required", []))
    for sub in node.get("allOf", []):
        req |= required_of(C, sub)
    return req


# What a job's status document holds only sometimes (the rest is always
# there, so required: generated types make optional what is not):
# exemplar_normals and exemplar_guide for a job with an exemplar normal map,
# the guide's camera and position passes when given, position_space when not
# world, the light's theta and phi or its keyframes (JobSpec's oneOf)
SOMETIMES = {"spec": {"exemplar_normals", "exemplar_guide"},
             "spec.guide": {"camera", "position", "position_space"},
             "spec.exemplar_guide": {"camera"},
             "spec.lighting": {"theta", "phi", "keyframes"}}


def always_required(C, what, job):
    """Every key of a status document the daemon sends (but those of
    SOMETIMES) is required by Job, JobSpec and its sections, so that the
    types generated from the document have it as sent."""
    sch = C.components["schemas"]
    spec = sch["JobSpec"]
    parts = [("", job, sch["Job"]), ("spec", job.get("spec"), spec)]
    for sec, s in C.deref(spec).get("properties", {}).items():
        if isinstance(s, dict):
            parts.append(("spec." + sec, (job.get("spec") or {}).get(sec), s))
            items = s.get("properties", {}).get("local", {}).get("items")
            for i, e in enumerate(((job.get("spec") or {}).get(sec) or {})
                                  .get("local", []) if items else []):
                parts.append(("spec.%s.local[%d]" % (sec, i), e, items))
    loose = []
    for where, value, schema in parts:
        if not isinstance(value, dict):
            continue
        extra = set(value) - required_of(C, schema) - SOMETIMES.get(where, set())
        loose += ["%s.%s" % (where, k) if where else k for k in sorted(extra)]
    R.check(not loose, "%s: every field the daemon sent is required (or one "
            "it sends only sometimes)" % what, ", ".join(loose))


def assets_and_jobs(C, d, ex, nm, big):
    r, a = call(C, d, "an upload", "POST", "/api/v1/assets", (201,), body=ex,
                headers={"Content-Type": "image/png"})
    ex_id = a["id"] if a else None
    call(C, d, "the same upload", "POST", "/api/v1/assets", (200,), body=ex,
         headers={"Content-Type": "image/png"})
    nm_id = d.upload_id(nm)
    r, _ = call(C, d, "an asset", "GET", "/api/v1/assets/" + ex_id, (200,))
    call(C, d, "an asset, revalidated", "GET", "/api/v1/assets/" + ex_id,
         (304,), headers={"If-None-Match": r.header("ETag")})
    call(C, d, "an asset's HEAD", "HEAD", "/api/v1/assets/" + ex_id, (200,))
    call(C, d, "no such asset", "GET", "/api/v1/assets/sha256:" + "0" * 64, (404,))
    call(C, d, "not an asset id", "GET", "/api/v1/assets/nope", (404,))
    call(C, d, "an upload of text", "POST", "/api/v1/assets", (415,),
         body=b"hello", headers={"Content-Type": "text/plain"})
    call(C, d, "an upload that is no PNG", "POST", "/api/v1/assets", (400,),
         body=b"GIF89a not a png at all", headers={"Content-Type": "image/png"})
    call(C, d, "a decompression bomb", "POST", "/api/v1/assets", (413,),
         body=lt.png_bomb(), headers={"Content-Type": "image/png"})
    call(C, d, "a cross-origin upload", "POST", "/api/v1/assets", (403,),
         body=ex, headers={"Content-Type": "image/png",
                           "Origin": "http://evil.example"})

    job = {"name": "contract", "exemplar": ex_id, "normals": nm_id,
           "frames": 2, "lighting": {"phi": [-20, 20]},
           "layers": ["final", "clusters"]}
    r, doc = call(C, d, "a JSON job", "POST", "/api/v1/jobs", (202,), body=job)
    jid = doc["id"]
    always_required(C, "a JSON job", doc)
    ctype, body = lt.multipart([
        ("job", None, "application/json", b'{"frames": 2, "layers": ["final"]}'),
        ("exemplar", "ex.png", "image/png", ex),
        ("normal", "nm.png", "image/png", nm)])
    r, mdoc = call(C, d, "a multipart job", "POST", "/api/v1/jobs", (202,),
                   body=body, headers={"Content-Type": ctype})
    mid = mdoc["id"]
    ctype, body = lt.multipart([("exemplar", "ex.png", "image/png", ex)])
    call(C, d, "multipart without a job part", "POST", "/api/v1/jobs", (400,),
         body=body, headers={"Content-Type": ctype})
    ctype, body = lt.multipart([("job", None, None, b"{}"),
                                ("extra", None, None, b"x")])
    call(C, d, "multipart with an unknown part", "POST", "/api/v1/jobs", (400,),
         body=body, headers={"Content-Type": ctype})
    call(C, d, "a job that is no JSON", "POST", "/api/v1/jobs", (400,),
         body="{not json", headers={"Content-Type": "application/json"})
    call(C, d, "a job of another type", "POST", "/api/v1/jobs", (415,),
         body="x", headers={"Content-Type": "text/plain"})
    call(C, d, "an invalid job", "POST", "/api/v1/jobs", (422,),
         body=dict(job, params={"k": 0}))
    call(C, d, "a job with an unknown field", "POST", "/api/v1/jobs", (422,),
         body=dict(job, colour="red"))
    call(C, d, "a job naming no asset", "POST", "/api/v1/jobs", (422,),
         body=dict(job, normals="sha256:" + "1" * 64))
    call(C, d, "a job over 1 MiB", "POST", "/api/v1/jobs", (413,),
         body=json.dumps(dict(job, name="x" * (1 << 20))),
         headers={"Content-Type": "application/json"})

    pv = {"job": job, "frame": 1, "size": 64}
    call(C, d, "a preview", "POST", "/api/v1/preview", (200,), body=pv)
    call(C, d, "a preview from the cache", "POST", "/api/v1/preview", (200,),
         body=dict(pv, job=dict(job, params={"alpha": 2.0})))
    call(C, d, "a preview of a frame past the job's", "POST",
         "/api/v1/preview", (422,), body=dict(pv, frame=5))
    call(C, d, "a preview naming no asset", "POST", "/api/v1/preview", (422,),
         body=dict(pv, job=dict(job, normals="sha256:" + "1" * 64)))
    call(C, d, "a preview that is no JSON", "POST", "/api/v1/preview", (400,),
         body="{", headers={"Content-Type": "application/json"})
    call(C, d, "a preview of another type", "POST", "/api/v1/preview", (415,),
         body="x", headers={"Content-Type": "text/plain"})

    call(C, d, "a job", "GET", "/api/v1/jobs/" + jid, (200,))
    call(C, d, "no such job", "GET", "/api/v1/jobs/" + "f" * 32, (404,))
    call(C, d, "not a job id", "GET", "/api/v1/jobs/nope", (404,))
    call(C, d, "the jobs", "GET", "/api/v1/jobs", (200,))
    call(C, d, "the jobs, filtered", "GET", "/api/v1/jobs?status=queued&limit=5",
         (200,))
    call(C, d, "the jobs, a bad status", "GET", "/api/v1/jobs?status=lost", (400,))
    call(C, d, "the jobs, a bad limit", "GET", "/api/v1/jobs?limit=0", (400,))

    d.wait_job(jid, timeout=120)
    d.wait_job(mid, timeout=120)
    _, fin = call(C, d, "a finished job", "GET", "/api/v1/jobs/" + jid, (200,))
    if fin:
        always_required(C, "a finished job", fin)
    # the other shapes of a spec: keyframes, a light spot, a sequence
    _, kdoc = call(C, d, "a job with keyframes and a light spot", "POST",
                   "/api/v1/jobs", (202,),
                   body=dict(job, normals=[nm_id, nm_id], layers=["final"],
                             lighting={"keyframes": [
                                 {"frame": 0, "theta": 0, "phi": -10},
                                 {"frame": 1, "theta": 5, "phi": 10}]},
                             edits={"local": [{"x": 0.5, "y": 0.5,
                                               "radius": 0.3,
                                               "strength": 1}]}))
    if kdoc:
        always_required(C, "a job with keyframes and a light spot", kdoc)
        call(C, d, "a job with keyframes, cancelled", "POST",
             "/api/v1/jobs/%s/cancel" % kdoc["id"], (200,))
    events(C, d, "a job's events", "/api/v1/jobs/%s/events" % jid)
    events(C, d, "a job's events after 1", "/api/v1/jobs/%s/events?last_event_id=1" % jid)
    call(C, d, "events, a bad Last-Event-ID", "GET",
         "/api/v1/jobs/%s/events" % jid, (400,), headers={"Last-Event-ID": "x"})
    call(C, d, "events of no such job", "GET",
         "/api/v1/jobs/%s/events" % ("e" * 32), (404,))

    fr = "/api/v1/jobs/%s/frames/" % jid
    r, _ = call(C, d, "a frame", "GET", fr + "0.png", (200,))
    call(C, d, "a frame, revalidated", "GET", fr + "0.png", (304,),
         headers={"If-None-Match": r.header("ETag")})
    call(C, d, "a frame's layer", "GET", fr + "1.png?layer=clusters", (200,))
    call(C, d, "a layer the job does not render", "GET",
         fr + "0.png?layer=detail", (404,))
    call(C, d, "not a layer", "GET", fr + "0.png?layer=gloss", (400,))
    call(C, d, "no such frame", "GET", fr + "7.png", (404,))
    call(C, d, "a frame of no such job", "GET",
         "/api/v1/jobs/%s/frames/0.png" % ("d" * 32), (404,))
    r = d.request("GET", "/api/v1/jobs/%s/frames.zip" % jid)
    check_answer(C, "the zip", "GET", "/api/v1/jobs/%s/frames.zip" % jid, r, (200,))
    R.check(r.body[:4] == b"PK\x03\x04", "the zip is a zip", r.body[:8])
    call(C, d, "the zip of no such job", "GET",
         "/api/v1/jobs/%s/frames.zip" % ("c" * 32), (404,))

    call(C, d, "cancelling a finished job", "POST",
         "/api/v1/jobs/%s/cancel" % jid, (200,))
    call(C, d, "cancelling no such job", "POST",
         "/api/v1/jobs/%s/cancel" % ("b" * 32), (404,))
    call(C, d, "a cross-origin delete", "DELETE", "/api/v1/jobs/" + mid, (403,),
         headers={"Origin": "http://evil.example"})
    call(C, d, "a delete", "DELETE", "/api/v1/jobs/" + mid, (204,))
    call(C, d, "a deleted job", "GET", "/api/v1/jobs/" + mid, (200, 404))

    # a slow job: its frames and zip before they are rendered, its events
    # beside a second stream over max_event_streams = 1, then a cancel
    big_ex, big_nm = big
    slow = {"exemplar": d.upload_id(big_ex), "normals": d.upload_id(big_nm),
            "frames": 40, "edits": {"posterize": 256}}
    sid = d.submit(slow)
    call(C, d, "the last frame, early", "GET",
         "/api/v1/jobs/%s/frames/39.png" % sid, (200, 404))
    call(C, d, "the zip, early", "GET", "/api/v1/jobs/%s/frames.zip" % sid,
         (200, 404))
    c = d.connect(30)
    try:
        c.request("GET", "/api/v1/jobs/%s/events" % sid)
        held = c.getresponse()
        check_answer(C, "a held event stream", "GET",
                     "/api/v1/jobs/%s/events" % sid,
                     lt.Resp(held.status, held.headers, b"", 0), (200,))
        call(C, d, "a second event stream", "GET",
             "/api/v1/jobs/%s/events" % sid, (429,))
    finally:
        c.close()
    call(C, d, "cancelling a running job", "POST",
         "/api/v1/jobs/%s/cancel" % sid, (200,))
    call(C, d, "deleting a job", "DELETE", "/api/v1/jobs/" + sid, (204,))
    call(C, d, "deleting it again", "DELETE", "/api/v1/jobs/" + sid, (204, 404))
    return jid


def with_tokens(C, d):
    """Tokens on: the public operations answer without one, the others 401,
    wrong tokens end in 429 too_many_failures."""
    d.token = None
    public, protected = [], []
    for key, item in C.doc["paths"].items():
        for m in METHODS:
            if m not in item:
                continue
            sec = item[m].get("security", C.doc.get("security"))
            path = re.sub(r"\{id\}", "0" * 32, key).replace("{n}", "0") \
                .replace("{file}", "index.html")
            (public if sec == [] else protected).append((m.upper(), path))
    for m, p in public:
        call(C, d, "public, no token", m, p, (200,))
    for m, p in protected:
        kw = {}
        if m == "POST":
            kw = {"body": b"{}", "headers": {"Content-Type": "application/json"}}
        call(C, d, "no token", m, p, (401,), **kw)
    call(C, d, "an unknown path, no token", "GET", "/api/v1/no-such-thing", (401,))
    call(C, d, "the token", "GET", "/api/v1/info", (200,), token=GOOD)
    for i in range(10):
        call(C, d, "wrong token %d" % (i + 1), "GET", "/api/v1/jobs", (401,),
             token="wrong-token-%02d-xxxxxxxxxxxxxxxxxxxx" % i)
    call(C, d, "the backoff", "GET", "/api/v1/jobs", (429,),
         token="wrong-token-10-xxxxxxxxxxxxxxxxxxxx")
    call(C, d, "the right token during the backoff", "GET", "/api/v1/jobs",
         (200,), token=GOOD)
    call(C, d, "the backoff spares public routes", "GET",
         "/api/v1/openapi.json", (200,))


GOOD = "contract-test-token-0123456789abcdef0123"


def body(exe, cli, tmp):
    lt.note("validator: jsonschema %s (%s), Python %s"
            % (version_of("jsonschema"), jsonschema.__file__,
               sys.version.split()[0]))
    ex, nm = lt.sample_pngs(cli, os.path.join(tmp, "in32"), 32)
    big = lt.sample_pngs(cli, os.path.join(tmp, "in128"), 128)
    conf = os.path.join(tmp, "plain.conf")
    with open(conf, "w") as f:
        f.write("max_event_streams = 1\n")
    d = lt.Daemon(exe, os.path.join(tmp, "state"),
                  os.path.join(tmp, "plain.log"), workers=1, config=conf)
    d.start()
    C = lt.section(R, "the document", document, d)
    if C is None:
        return
    lt.section(R, "the document's own checks", check_document, C)
    lt.section(R, "operations",
               lambda: check_info_tables(C, operations(C, d)))
    lt.section(R, "assets and jobs", assets_and_jobs, C, d, ex, nm, big)
    tokens = os.path.join(tmp, "tokens")
    with open(tokens, "w") as f:
        f.write(GOOD + "\n")
    os.chmod(tokens, 0o600)
    tconf = os.path.join(tmp, "tokens.conf")
    with open(tconf, "w") as f:
        f.write("tokens_file = %s\n" % tokens)
    t = lt.Daemon(exe, os.path.join(tmp, "state-tokens"),
                  os.path.join(tmp, "tokens.log"), workers=1, config=tconf)
    lt.section(R, "tokens", lambda: (t.start(), with_tokens(C, t)))


if __name__ == "__main__":
    sys.exit(lt.run_test(R, "openapi", body))
