/* litblit's entry point: picks the command. */
#include "config.h"

#include <stdio.h>
#include <string.h>

#include "cli/cli.h"
#include "cli/report.h"
#include "core/heap.h"

static void
usage(FILE *f)
{
	fputs("Usage: litblit COMMAND [options]\n"
	      "Lighting-aware stylised animation: transfer a painted lit sphere onto\n"
	      "normal maps, frame by frame, with moving light.\n"
	      "\n"
	      "Commands:\n"
	      "  render [JOB.json] [flags]  render a job's frames into a folder\n"
	      "  demo [-o DIR]              render the built-in sample (32 frames)\n"
	      "  sample -o DIR              write the built-in sample's files\n"
	      "  preview JOB.json [flags]   one frame of a job, small and fast\n"
	      "  encode DIR -o OUT          frames in a folder into an animation\n"
	      "                             (.webp, .mp4, .webm, .gif)\n"
	      "\n"
	      "`litblit COMMAND --help` lists a command's flags; see litblit(1).\n",
	      f);
}

int
main(int argc, char **argv)
{
	const char *cmd;

	lb_heap_tune();
	lb_heap_hugepages((size_t)192 << 20);

	if (argc < 2) {
		usage(stderr);
		return LB_EXIT_USAGE;
	}
	cmd = argv[1];
	if (strcmp(cmd, "-h") == 0 || strcmp(cmd, "--help") == 0 ||
	    strcmp(cmd, "help") == 0) {
		usage(stdout);
		return LB_EXIT_OK;
	}
	if (strcmp(cmd, "-V") == 0 || strcmp(cmd, "--version") == 0 ||
	    strcmp(cmd, "version") == 0) {
		lb_cli_version();
		return LB_EXIT_OK;
	}
	if (strcmp(cmd, "render") == 0)
		return lb_cli_render_main(argc - 1, argv + 1);
	if (strcmp(cmd, "demo") == 0)
		return lb_cli_demo_main(argc - 1, argv + 1);
	if (strcmp(cmd, "sample") == 0)
		return lb_cli_sample_main(argc - 1, argv + 1);
	if (strcmp(cmd, "preview") == 0)
		return lb_cli_preview_main(argc - 1, argv + 1);
	if (strcmp(cmd, "encode") == 0)
		return lb_cli_encode_main(argc - 1, argv + 1);
	lb_cli_err("unknown command '%s' (render, demo, sample, preview, encode; see litblit --help)",
		   cmd);
	return LB_EXIT_USAGE;
}
