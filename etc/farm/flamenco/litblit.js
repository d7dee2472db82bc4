// litblit as a Flamenco 3 job type. Copy this file into the `scripts/`
// folder next to the flamenco-manager executable and restart the Manager;
// the job type is named after the file: "litblit".
//
// Settings to give when submitting (see doc/farm.md):
//   job_file    the litblit job file (JSON), on storage the Workers share
//   out_dir     the output folder, shared as well
//   frames      0-based frames to render, e.g. "0-99" (Flamenco syntax:
//               "0-9,20-29" works too)
//   chunk_size  frames per task (default 10)
//   litblit_cmd the litblit binary on the Workers (default "litblit"; a
//               two-way variable such as "{litblit}" works as well)
//
// Each task runs `litblit render JOB --range A-B -o DIR --progress plain`
// for its chunk; the "Saved: 'PATH'" lines land in the task log. A task
// fails when litblit exits non-zero, and a re-queued task skips the frames
// already present and valid in out_dir. out_dir/litblit.json records the
// job its frames belong to: a task of another job on out_dir exits 2.

const JOB_TYPE = {
    label: "litblit render",
    settings: [
        { key: "job_file", type: "string", subtype: "file_path", required: true,
          description: "The litblit job file (JSON)" },
        { key: "out_dir", type: "string", subtype: "dir_path", required: true,
          description: "Output folder for the frames" },
        { key: "frames", type: "string", required: true, default: "0-31",
          description: "0-based frames to render, e.g. 0-99" },
        { key: "chunk_size", type: "int32", default: 10,
          description: "Frames per task" },
        { key: "litblit_cmd", type: "string", default: "litblit",
          description: "litblit binary on the Workers" },
    ]
};

function compileJob(job) {
    const settings = job.settings;
    // frameChunker("0-99", 10) gives "0-9", "10-19", ...; a chunk of a
    // frame list with holes ("1,3-4") becomes one command per piece.
    const chunks = frameChunker(settings.frames, settings.chunk_size);

    for (const chunk of chunks) {
        const task = author.Task(`render-${chunk}`, "misc");
        for (const piece of chunk.split(",")) {
            const range = piece.trim();   // "A-B" or "A": --range takes both
            task.addCommand(author.Command("exec", {
                exe: settings.litblit_cmd,
                args: ["render", settings.job_file, "--range", range,
                       "-o", settings.out_dir, "--progress", "plain"],
            }));
        }
        job.addTask(task);
    }
}
