/* Render one frame with liblitblit: the light turned to theta/phi
 * degrees, written as a PNG.
 *
 *   cc render_one.c $(pkg-config --cflags --libs litblit) -o render_one
 *   ./render_one sphere.png normals.png 20 -30 frame.png */
#include <stdio.h>
#include <stdlib.h>

#include <litblit/litblit.h>

int
main(int argc, char **argv)
{
	lb_report *rep = lb_report_new();
	lb_settings *set = lb_settings_new();
	lb_exemplar *ex = NULL;
	lb_normals *map = NULL;
	lb_renderer *r = NULL;
	unsigned char *rgba = NULL;
	int ok = 0;

	if (argc != 6) {
		fprintf(stderr, "usage: %s EXEMPLAR.png NORMALS THETA PHI OUT.png\n", argv[0]);
		return 2;
	}
	if (rep == NULL || set == NULL)
		return 1;
	/* one frame, the light at theta/phi from start to end */
	if (lb_settings_set(set, "frames", "1", rep) == LB_STATUS_OK &&
	    lb_settings_set(set, "lighting.theta[0]", argv[3], rep) == LB_STATUS_OK &&
	    lb_settings_set(set, "lighting.phi[0]", argv[4], rep) == LB_STATUS_OK &&
	    (ex = lb_exemplar_load(argv[1], rep)) != NULL &&
	    (map = lb_normals_load(argv[2], rep)) != NULL &&
	    (r = lb_renderer_new(set, ex, (const lb_normals *const *)&map, 1, rep)) != NULL &&
	    (rgba = malloc((size_t)lb_renderer_width(r) * lb_renderer_height(r) * 4)) != NULL &&
	    lb_renderer_render(r, 0, rgba, (size_t)lb_renderer_width(r) * 4, rep) == LB_STATUS_OK &&
	    lb_write_png(argv[5], rgba, lb_renderer_width(r), lb_renderer_height(r),
			 (size_t)lb_renderer_width(r) * 4, 8, 6, rep) == LB_STATUS_OK)
		ok = 1;
	for (size_t i = 0; i < lb_report_warning_count(rep); i++)
		fprintf(stderr, "warning: %s\n", lb_report_warning(rep, i));
	if (!ok)
		fprintf(stderr, "error: %s\n", lb_report_status(rep) != LB_STATUS_OK ?
			lb_report_message(rep) : "out of memory");
	free(rgba);
	lb_renderer_free(r);
	lb_normals_free(map);
	lb_exemplar_free(ex);
	lb_settings_free(set);
	lb_report_free(rep);
	return ok ? 0 : 1;
}
