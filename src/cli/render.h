/* `litblit render`'s engine: prepare the plan once, render a frame range on a
 * thread pool, write every requested layer of a frame atomically, skip
 * frames already present, report progress. Also used by `litblit demo`. */
#ifndef LB_CLI_RENDER_H
#define LB_CLI_RENDER_H

#include "cli/report.h"
#include "core/guide.h"
#include "core/plan.h"
#include "core/spec.h"

/* How to run a render. */
typedef struct lb_cli_run {
	const char *out_dir;	/* created with parents */
	int first, last;	/* frames to render, inclusive, within the job */
	int threads;		/* >= 1 */
	lb_progress_mode progress;
	int overwrite;		/* re-render frames already present */
} lb_cli_run;

/* Render `spec` (checked, inputs as file paths) as `run` says. Prints
 * progress and errors; returns the exit status: LB_EXIT_OK, LB_EXIT_USAGE
 * for unreadable or invalid inputs, LB_EXIT_FAIL for a render or write
 * failure. */
int lb_cli_render(const lb_spec *spec, const lb_cli_run *run);

/* Say on stderr how much of the normals map (frame f's) needs the
 * painting shows, when that is less than all (an exemplar with its own
 * normal map; the sphere shows every normal): "litblit: warning:
 * exemplar_normals: the exemplar shows P % of the normals frame F needs;
 * ...". Render's, and preview's with the preview's plan. */
void lb_cli_warn_coverage(const lb_spec *spec, const lb_plan *plan, int f,
			  const lb_guide *map);

/* Digits of the frame numbers in file names: 4, more when frames > 10000. */
int lb_cli_frame_digits(int frames);

/* DIR/frame_0007.png for the final layer, DIR/<layer>_0007.png for the
 * others; malloc'd, NULL when out of memory. */
char *lb_cli_layer_path(const char *dir, lb_layer l, int f, int digits);

#endif
