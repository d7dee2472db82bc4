// A small litblitd client as a script writer writes one, against the types
// openapi-typescript generates from the served contract (run.sh writes them
// to litblitd.ts beside this file). Type-checked with tsc --strict, never
// run. No optional chaining and no non-null assertions: it compiles only
// when what the daemon always sends is required in the contract and typed
// as it is sent (a frame number a number, not a string).
import type { components, paths } from "./litblitd";

type Schemas = components["schemas"];
type Job = paths["/api/v1/jobs/{id}"]["get"]["responses"][200]["content"]["application/json"];
type JobList = paths["/api/v1/jobs"]["get"]["responses"][200]["content"]["application/json"];
type Submitted = paths["/api/v1/jobs"]["post"]["responses"][202]["content"]["application/json"];
type JobRequest = paths["/api/v1/jobs"]["post"]["requestBody"]["content"]["application/json"];
type Asset = paths["/api/v1/assets"]["post"]["responses"][201]["content"]["application/json"];
type Info = paths["/api/v1/info"]["get"]["responses"][200]["content"]["application/json"];
type FramePath = paths["/api/v1/jobs/{id}/frames/{n}.png"]["get"]["parameters"]["path"];
type FrameQuery = NonNullable<paths["/api/v1/jobs/{id}/frames/{n}.png"]["get"]["parameters"]["query"]>;
type ApiError = Schemas["Error"];

export class Client {
	constructor(private readonly base: string, private readonly token: string | null = null) {}

	private async call<T>(method: string, path: string, body?: unknown): Promise<T> {
		const headers: Record<string, string> = {};
		if (this.token !== null) headers["Authorization"] = `Bearer ${this.token}`;
		if (body !== undefined) headers["Content-Type"] = "application/json";
		const r = await fetch(this.base + path, {
			method,
			headers,
			body: body === undefined ? undefined : JSON.stringify(body),
		});
		if (!r.ok) {
			const e = (await r.json()) as ApiError;
			// code and message are always there; field only sometimes
			const where: string = e.error.field === undefined ? "" : ` (${e.error.field})`;
			throw new Error(`${r.status} ${e.error.code}${where}: ${e.error.message}`);
		}
		return (await r.json()) as T;
	}

	async upload(png: Blob): Promise<Asset> {
		const r = await fetch(this.base + "/api/v1/assets", {
			method: "POST",
			headers: { "Content-Type": "image/png" },
			body: png,
		});
		const a = (await r.json()) as Asset;
		const pixels: number = a.width * a.height;
		if (pixels <= 0 || a.id.length === 0) throw new Error("a strange asset");
		return a;
	}

	submit(job: JobRequest): Promise<Submitted> {
		return this.call<Submitted>("POST", "/api/v1/jobs", job);
	}

	job(id: string): Promise<Job> {
		return this.call<Job>("GET", `/api/v1/jobs/${id}`);
	}

	jobs(): Promise<JobList> {
		return this.call<JobList>("GET", "/api/v1/jobs");
	}

	info(): Promise<Info> {
		return this.call<Info>("GET", "/api/v1/info");
	}

	frameUrl(p: FramePath, q: FrameQuery): string {
		const layer = q.layer === undefined ? "" : `?layer=${q.layer}`;
		return `${this.base}/api/v1/jobs/${p.id}/frames/${p.n.toFixed(0)}.png${layer}`;
	}
}

// What a render script reads of a job: all of it there, all of it typed.
export function describe(job: Job): string[] {
	const spec = job.spec;
	const out: string[] = [];
	const k: number = spec.params.k;
	const sigma: number = spec.params.sigma;
	const seed: number = spec.params.seed;
	const frames: number = spec.frames;
	const fps: number = spec.fps;
	out.push(`${job.id} ${spec.name} ${spec.mode}: ${frames} frames at ${fps.toFixed(1)} fps`);
	out.push(`k=${k + 0} sigma=${sigma.toFixed(3)} seed=${seed} sampling=${spec.params.sampling.toUpperCase()}`);
	out.push(`exemplar ${spec.exemplar.slice(7)}, layers ${spec.layers.join(",")}`);
	const normals: string[] = typeof spec.normals === "string" ? [spec.normals] : spec.normals;
	out.push(`${normals.length} normal map(s)`);
	const seconds: number = frames / fps;
	out.push(`${seconds.toFixed(2)} s of ${spec.output.bit_depth}-bit PNGs, compression ${spec.output.compression}`);
	out.push(`guide: ${spec.guide.space} y ${spec.guide.y} z ${spec.guide.z} fov ${spec.guide.fov.toFixed(0)} layer "${spec.guide.layer}"`);
	out.push(`shot: frames ${spec.shot.first}..${spec.shot.first + frames - 1} of ${spec.shot.frames}`);
	out.push(`edits: ${spec.edits.local.length} spot(s), posterize ${spec.edits.posterize}, smooth ${spec.edits.smooth.toFixed(2)}`);
	for (const e of spec.edits.local) {
		const [dx, dy, dz] = e.dir;
		out.push(`  spot at ${e.x}, ${e.y} r ${e.radius} towards ${dx + dy + dz}`);
	}
	// the light: a sweep from start to end, or keyframes
	const light = spec.lighting;
	if (light.keyframes === undefined) {
		const swing: number = light.phi[1] - light.phi[0];
		const tilt: number = light.theta[1] - light.theta[0];
		out.push(`light: swings ${swing} deg, tilts ${tilt} deg, ${light.interpolation}`);
	} else {
		for (const kf of light.keyframes) {
			const f: number = kf.frame;
			out.push(`light at frame ${f}: ${kf.theta + 0}, ${kf.phi + 0}`);
		}
	}
	// exemplar_guide is there exactly when exemplar_normals is
	if (spec.exemplar_guide !== undefined) out.push(`exemplar normals: ${spec.exemplar_guide.space}`);
	// the frames on disk: numbers, ascending
	const last: number = job.frames.length === 0 ? -1 : job.frames[job.frames.length - 1].index;
	out.push(`${job.progress.done}/${job.progress.total} done, last frame ${last + 1 - 1}`);
	out.push(`status ${job.status}, error ${job.error === null ? "none" : job.error.trim()}, ${job.warnings.length} warning(s)`);
	out.push(`created ${job.created_at}, started ${job.started_at === null ? "-" : job.started_at}`);
	return out;
}

// The frames to fetch: a frame number is a number, path parameter and all.
export function frameUrls(c: Client, job: Job): string[] {
	const urls: string[] = [];
	for (let n = 0; n < job.spec.frames; n++) {
		const p: FramePath = { id: job.id, n };
		urls.push(c.frameUrl(p, { layer: "final" }));
	}
	for (const f of job.frames) {
		const n: FramePath["n"] = f.index;
		urls.push(c.frameUrl({ id: job.id, n: n + 0 }, {}));
	}
	return urls;
}

// An event stream's frame event, and the service's limits
export function nextFrame(ev: Schemas["FrameEvent"]): number {
	return ev.index + 1;
}

export function fits(info: Info, job: Job): boolean {
	const maxK: number = info.limits.max_k;
	const kDef = info.defaults["params.k"];
	return job.spec.params.k <= maxK && job.spec.params.k >= kDef.min && job.spec.frames <= info.limits.max_frames;
}

export async function main(base: string, exemplar: Blob, normals: Blob): Promise<void> {
	const c = new Client(base);
	const ex = await c.upload(exemplar);
	const nm = await c.upload(normals);
	const sub = await c.submit({ exemplar: ex.id, normals: nm.id, frames: 2, params: { k: 64 } });
	const job = await c.job(sub.id);
	const info = await c.info();
	if (!fits(info, job)) throw new Error("over the daemon's limits");
	for (const line of describe(job)) console.log(line);
	for (const u of frameUrls(c, job)) console.log(u);
	const list = await c.jobs();
	console.log(`${list.jobs.length} job(s), newest ${list.jobs.length > 0 ? list.jobs[0].id : "-"}`);
}
