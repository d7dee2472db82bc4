ACLOCAL_AMFLAGS = -I m4
AM_CPPFLAGS = -I$(top_srcdir)/src -I$(top_builddir) \
	-I$(top_srcdir)/include -I$(top_builddir)/include
AM_CFLAGS = $(LB_CFLAGS) $(WARN_CFLAGS)

noinst_LTLIBRARIES = libcore.la libio.la

# src/core: the method on in-memory buffers; no I/O, no globals; no thread
# outlives a call (prepare.c's second half is joined before it returns).
libcore_la_SOURCES = \
	src/core/error.c src/core/error.h \
	src/core/utf8.c src/core/utf8.h \
	src/core/image.c src/core/image.h \
	src/core/spec.c src/core/spec.h \
	src/core/guide.c src/core/guide.h \
	src/core/inspect.c src/core/inspect.h \
	src/core/rng.h src/core/clock.h src/core/simd.h \
	src/core/cancel.c src/core/cancel.h \
	src/core/shrink.c src/core/shrink.h \
	src/core/preview.c src/core/preview.h \
	src/core/lighting.c src/core/lighting.h \
	src/core/blur.c src/core/blur.h \
	src/core/separate.c src/core/separate.h \
	src/core/exmap.c src/core/exmap.h \
	src/core/litsphere.c src/core/litsphere.h \
	src/core/kmeans.c src/core/kmeans.h src/core/kmeans_int.h \
	src/core/kmeans_search.c src/core/kmeans_index.c \
	src/core/kmeans_test.h \
	src/core/kmeans_normals.c \
	src/core/kmeans_surface.c src/core/kmeans_surface_argmin.c \
	src/core/kmeans_start.c src/core/kmeans_grid.c src/core/kmeans_grid.h \
	src/core/edits.c src/core/edits.h \
	src/core/styleblit.c src/core/styleblit.h \
	src/core/styleblit_src.c src/core/styleblit_src.h src/core/styleblit_test.h \
	src/core/layers.c src/core/layers.h \
	src/core/transfer.c src/core/transfer.h \
	src/core/plan.c src/core/plan.h src/core/plan_int.h \
	src/core/plan_render.c \
	src/core/prepare.c src/core/prepare.h \
	src/core/heap.c src/core/heap.h \
	src/core/sample_exemplar.c src/core/sample_golem.c src/core/sample.h

# src/io: PNG (libpng), OpenEXR (OpenEXRCore), maps in either, the job
# document (jansson), files.
libio_la_SOURCES = \
	src/io/file.c src/io/file.h \
	src/io/png_load.c src/io/png_save.c src/io/png_err.c \
	src/io/png.h src/io/png_int.h \
	src/io/exr.c src/io/exr.h src/io/exr_int.h src/io/exr_src.c \
	src/io/exr_header.c \
	src/io/exr_channels.c src/io/exr_decode.c src/io/exr_verify.c \
	src/io/map.c src/io/map.h \
	src/io/job.c src/io/job.h src/io/job_int.h \
	src/io/job_fields.c src/io/job_refs.c src/io/job_guide.c \
	src/io/job_lighting.c src/io/job_edits.c \
	src/io/job_dump.c \
	src/io/manifest.c src/io/manifest.h \
	src/io/anim_format.c src/io/anim.h \
	src/io/anim.c src/io/anim_int.h \
	src/io/anim_webp.c \
	src/io/field.c src/io/field.h \
	src/io/anim_av.c src/io/anim_av.h \
	src/io/anim_video.c src/io/anim_gif.c
# libwebp and FFmpeg: only the animation writer (src/io/anim*.c) uses them
ANIM_LIBS = $(WEBP_LIBS) $(AV_LIBS)
libio_la_CFLAGS = $(AM_CFLAGS) $(PNG_CFLAGS) $(EXR_CFLAGS) $(JANSSON_CFLAGS) \
	$(WEBP_CFLAGS) $(AV_CFLAGS) $(NETTLE_CFLAGS)
libio_la_LIBADD = $(PNG_LIBS) $(EXR_LIBS) $(JANSSON_LIBS) $(ANIM_LIBS) \
	$(NETTLE_LIBS)

# src/lib: liblitblit, the public C library (include/litblit/): the core
# and io layers with an API of opaque handles over them. Its exports are
# src/lib/litblit.map's: the public API in the version node LITBLIT_0,
# and the calls litblit and litblitd make into the layers below in
# LITBLIT_PRIVATE; everything else is local (tests/lib/test_symbols.sh).
# The two programs link this library, so the renderer exists once.
lib_LTLIBRARIES = liblitblit.la
liblitblit_la_SOURCES = \
	src/lib/lib_int.h \
	src/lib/version.c \
	src/lib/report.c \
	src/lib/inputs.c \
	src/lib/settings.c \
	src/lib/renderer.c
liblitblit_la_CFLAGS = $(AM_CFLAGS) $(JANSSON_CFLAGS)
liblitblit_la_LIBADD = libio.la libcore.la $(PNG_LIBS) $(EXR_LIBS) \
	$(JANSSON_LIBS) $(ANIM_LIBS) $(NETTLE_LIBS)
liblitblit_la_LDFLAGS = -version-info $(LB_LT_VERSION) \
	-Wl,--version-script=$(srcdir)/src/lib/litblit.map
EXTRA_liblitblit_la_DEPENDENCIES = src/lib/litblit.map
litblitincludedir = $(includedir)/litblit
litblitinclude_HEADERS = include/litblit/litblit.h include/litblit/report.h \
	include/litblit/inputs.h include/litblit/settings.h \
	include/litblit/renderer.h
nodist_litblitinclude_HEADERS = include/litblit/version.h
pkgconfigdir = $(libdir)/pkgconfig
nodist_pkgconfig_DATA = litblit.pc
EXTRA_DIST = src/lib/litblit.map include/litblit/version.h.in litblit.pc.in

bin_PROGRAMS = litblit
sbin_PROGRAMS = litblitd
litblit_SOURCES = \
	src/cli/main.c src/cli/cli.h \
	src/cli/options.c src/cli/options.h \
	src/cli/help.c src/cli/help.h \
	src/cli/job_flags.c src/cli/job_flags.h \
	src/cli/parse.c src/cli/parse.h \
	src/cli/render.c src/cli/render.h src/cli/render_cmd.c \
	src/cli/pool.c src/cli/pool.h \
	src/cli/report.c src/cli/report.h \
	src/cli/inputs.c src/cli/inputs.h \
	src/cli/sample_cmd.c src/cli/preview_cmd.c \
	src/cli/encode.c src/cli/encode.h
litblit_CFLAGS = $(AM_CFLAGS) $(PNG_CFLAGS) $(JANSSON_CFLAGS)
litblit_LDADD = liblitblit.la $(PNG_LIBS) $(JANSSON_LIBS)

# src/server: litblitd, the render service (libmicrohttpd, libinih,
# nettle, libarchive). One convenience library per folder, the
# dependencies pointing one way (doc/hacking.md; checked by
# tests/check_layers.sh): api -> sched, store, http; sched -> store; all
# of them -> the base (conf, log). libserver.la holds them all but main, so
# tests link it.
SERVER_CFLAGS = $(PNG_CFLAGS) $(JANSSON_CFLAGS) $(MHD_CFLAGS) $(INIH_CFLAGS) \
	$(NETTLE_CFLAGS) $(ARCHIVE_CFLAGS) $(CURL_CFLAGS) \
	-DLBD_SYSCONFDIR='"$(sysconfdir)"' -DLBD_PKGDATADIR='"$(pkgdatadir)"' \
	-DLBD_LOCALSTATEDIR='"$(localstatedir)"' -DLBD_SRCDIR='"$(abs_top_srcdir)"' \
	-DLBD_BINDIR='"$(bindir)"' -DLBD_BUILDDIR='"$(abs_top_builddir)"'
SERVER_LIBS = $(MHD_LIBS) $(INIH_LIBS) $(NETTLE_LIBS) $(ARCHIVE_LIBS) $(CURL_LIBS) \
	$(PNG_LIBS) $(EXR_LIBS) $(JANSSON_LIBS) $(ANIM_LIBS)
noinst_LTLIBRARIES += libsrvbase.la libstore.la libsched.la libhttp.la \
	libapi.la libserver.la
# the base: the daemon's config and log
libsrvbase_la_SOURCES = \
	src/server/conf.c src/server/conf.h \
	src/server/log.c src/server/log.h
libsrvbase_la_CFLAGS = $(AM_CFLAGS) $(SERVER_CFLAGS)
# the state dir: assets, job folders, garbage collection
libstore_la_SOURCES = \
	src/server/store/store.c src/server/store/store.h \
	src/server/store/store_int.h src/server/store/store_path.c \
	src/server/store/store_count.c src/server/store/store_lock.h \
	src/server/store/store_lock.c src/server/store/store_refs.h \
	src/server/store/store_refs.c src/server/store/store_owner.h \
	src/server/store/store_owner.c src/server/store/store_gc.c \
	src/server/store/store_budget.c src/server/store/store_export.c \
	src/server/store/store_idem.c src/server/store/store_idem.h
libstore_la_CFLAGS = $(AM_CFLAGS) $(SERVER_CFLAGS)
# the scheduler: jobs, workers, recovery, the Slurm backend, exports
libsched_la_SOURCES = \
	src/server/sched/sched.h src/server/sched/sched_types.h \
	src/server/sched/sched_life.c \
	src/server/sched/sched_backend.h \
	src/server/sched/sched_local.c src/server/sched/sched_local.h \
	src/server/sched/sched_slurm.c src/server/sched/sched_slurm.h \
	src/server/sched/sched_slurm_cmd.c src/server/sched/sched_slurm_cmd.h \
	src/server/sched/sched_worker.c src/server/sched/sched_worker.h \
	src/server/sched/sched_job.c src/server/sched/sched_job.h \
	src/server/sched/sched_status.c src/server/sched/sched_status.h \
	src/server/sched/sched_subs.c src/server/sched/sched_subs.h \
	src/server/sched/sched_views.c src/server/sched/sched_views.h \
	src/server/sched/sched_metrics.c src/server/sched/sched_metrics.h \
	src/server/sched/sched_room.c src/server/sched/sched_room.h \
	src/server/sched/sched_check.c src/server/sched/sched_check.h \
	src/server/sched/sched_fair.c src/server/sched/sched_fair.h \
	src/server/sched/sched_assets.c src/server/sched/sched_assets.h \
	src/server/sched/sched_recover.c src/server/sched/sched_recover.h \
	src/server/sched/sched_spawn.c src/server/sched/sched_spawn.h \
	src/server/sched/sched_export.c src/server/sched/sched_export.h \
	src/server/sched/preview.c src/server/sched/preview.h \
	src/server/sched/pool.c src/server/sched/pool.h \
	src/server/sched/verify.c src/server/sched/verify.h
libsched_la_CFLAGS = $(AM_CFLAGS) $(SERVER_CFLAGS)
# the libmicrohttpd layer: knows no litblit resource
libhttp_la_SOURCES = \
	src/server/http/http.c src/server/http/http.h src/server/http/http_int.h \
	src/server/http/http_reply.c src/server/http/http_file.c \
	src/server/http/http_origin.c \
	src/server/http/http_route.c \
	src/server/http/http_body.c src/server/http/http_conn.c \
	src/server/http/http_linger.c
libhttp_la_CFLAGS = $(AM_CFLAGS) $(SERVER_CFLAGS)
# the API: the route table, auth, one file per resource
libapi_la_SOURCES = \
	src/server/api/api_idem.c src/server/api/api_wait.c \
	src/server/api/api_hooks.c src/server/api/api_hooks.h \
	src/server/api/api.h src/server/api/routes.c \
	src/server/api/auth.c src/server/api/auth.h \
	src/server/api/api_assets.c src/server/api/api_jobs.c \
	src/server/api/api_multipart.c src/server/api/api_parse.c \
	src/server/api/api_preview.c \
	src/server/api/api_coverage.c src/server/api/api_suspend.c \
	src/server/api/api_frames.c src/server/api/api_export.c \
	src/server/api/api_events.c \
	src/server/api/api_probes.c src/server/api/api_metrics.c \
	src/server/api/api_info.c src/server/api/static.c \
	src/server/api/api_docs.c src/server/api/api_errors.c \
	src/server/api/api_openapi.c \
	src/server/api/server.c
libapi_la_CFLAGS = $(AM_CFLAGS) $(SERVER_CFLAGS)
# The API's contract: doc/openapi.yaml is the source; the build turns it into
# JSON in a C string (python3 + PyYAML, found by configure) that the daemon
# serves at GET /api/v1/openapi.json. A build product: never committed.
nodist_libapi_la_SOURCES = src/server/api/openapi_json.c
src/server/api/openapi_json.c: $(srcdir)/doc/openapi.yaml $(srcdir)/scripts/openapi2c.py
	$(AM_V_GEN)$(MKDIR_P) src/server/api && \
	$(PYTHON3) $(srcdir)/scripts/openapi2c.py $(srcdir)/doc/openapi.yaml \
	  $(PACKAGE_VERSION) $@
CLEANFILES = src/server/api/openapi_json.c
libserver_la_SOURCES = \
	src/server/demo.c src/server/demo.h
libserver_la_CFLAGS = $(AM_CFLAGS) $(SERVER_CFLAGS)
libserver_la_LIBADD = libapi.la libhttp.la libsched.la libstore.la \
	libsrvbase.la $(SERVER_LIBS)

litblitd_SOURCES = src/server/main.c
litblitd_CFLAGS = $(AM_CFLAGS) $(SERVER_CFLAGS)
litblitd_LDADD = libserver.la liblitblit.la $(SERVER_LIBS)

dist_man_MANS = doc/litblit.1 doc/litblitd.8
dist_sysconf_DATA = etc/litblitd.conf
systemdunitdir = $(prefix)/lib/systemd/system
dist_systemdunit_DATA = systemd/litblitd.service
# The Blender add-on and its farm recipe, and the farm templates
blenderdir = $(pkgdatadir)/blender
dist_blender_DATA = etc/blender/litblit_blender.py etc/blender/README.md
dist_blender_SCRIPTS = etc/blender/litblit_chunks.sh
farmdir = $(pkgdatadir)/farm
# (slurm.sbatch is a script: sbatch runs it, and it can run by hand)
dist_farm_SCRIPTS = etc/farm/slurm.sbatch
dist_farm_DATA = etc/farm/README.md etc/farm/opencue.xml \
	etc/farm/deadline.job etc/farm/deadline.plugin.txt etc/farm/openjd.yaml \
	etc/farm/htcondor.sub
farmflamencodir = $(farmdir)/flamenco
dist_farmflamenco_DATA = etc/farm/flamenco/litblit.js
# The documentation in $(docdir), laid out as in the source so that the
# README's links hold
dist_doc_DATA = README.md LICENSE NEWS
nobase_dist_doc_DATA = doc/api.md doc/openapi.yaml doc/inputs.md doc/blender.md \
	doc/farm.md doc/security.md doc/architecture.md doc/performance.md \
	doc/hacking.md doc/library.md doc/library-api.md doc/blender-panel.png doc/coherence.jpg doc/deform-frames.png \
	doc/exr-writers.png doc/paint-over.png doc/sample.webp doc/form-desktop.png doc/form-phone.png
# The unit, litblitd(8) and litblitd.conf in the source name a
# --prefix=/usr --sysconfdir=/etc --localstatedir=/var install; the
# installed copies name this build's folders.
# (The unit keeps /var/lib/litblit: systemd's StateDirectory= is there
# whatever the prefix.)
unit_paths = sed -e 's|/usr/sbin/litblitd|$(sbindir)/litblitd|g' \
	-e 's|/etc/litblitd\.|$(sysconfdir)/litblitd.|g'
install_paths = $(unit_paths) \
	-e 's|/var/lib/litblit|$(localstatedir)/lib/litblit|g' \
	-e 's|/usr/share/litblit|$(pkgdatadir)|g' \
	-e 's|/usr/lib/systemd/system|$(systemdunitdir)|g'
install-data-hook:
	$(unit_paths) $(srcdir)/systemd/litblitd.service \
	    > $(DESTDIR)$(systemdunitdir)/litblitd.service
	$(install_paths) $(srcdir)/etc/litblitd.conf \
	    > $(DESTDIR)$(sysconfdir)/litblitd.conf
	$(install_paths) $(srcdir)/doc/litblitd.8 \
	    > $(DESTDIR)$(man8dir)/litblitd.8
wwwdir = $(pkgdatadir)/www
dist_www_DATA = $(wildcard $(srcdir)/www/*.html $(srcdir)/www/*.css $(srcdir)/www/*.js \
	$(srcdir)/www/*.png)

# Tests: cmocka unit tests per module, shell tests of the CLI.
TEST_CFLAGS = $(AM_CFLAGS) $(CMOCKA_CFLAGS) $(PNG_CFLAGS) $(JANSSON_CFLAGS)
TEST_LIBS = libio.la libcore.la $(CMOCKA_LIBS) $(PNG_LIBS) $(EXR_LIBS) $(JANSSON_LIBS) \
	$(ANIM_LIBS)

unit_tests = \
	tests/unit/test_spec \
	tests/unit/test_separate \
	tests/unit/test_lighting \
	tests/unit/test_litsphere \
	tests/unit/test_inspect \
	tests/unit/test_kmeans \
	tests/unit/test_edits \
	tests/unit/test_styleblit \
	tests/unit/test_exmap \
	tests/unit/test_plan \
	tests/unit/test_preview \
	tests/unit/test_sample \
	tests/unit/test_png \
	tests/unit/test_exr \
	tests/unit/test_map \
	tests/unit/test_file \
	tests/unit/test_anim \
	tests/unit/test_job \
	tests/unit/test_store \
	tests/unit/test_sched \
	tests/unit/test_utf8 \
	tests/unit/test_guide \
	tests/unit/test_transfer \
	tests/unit/test_conf \
	tests/unit/test_lib

# the public library as a program sees it: its headers, the shared
# library (tests/unit/test_lib.c)
tests_unit_test_lib_SOURCES = tests/unit/test_lib.c
tests_unit_test_lib_CPPFLAGS = -I$(top_srcdir)/include -I$(top_builddir)/include
tests_unit_test_lib_CFLAGS = $(AM_CFLAGS) $(CMOCKA_CFLAGS)
tests_unit_test_lib_LDADD = liblitblit.la $(CMOCKA_LIBS) -lm -lpthread

# exrgen: OpenEXR normal passes for the shell and integration tests
check_PROGRAMS = tests/exrgen
# the library's example, against the build tree as a user's program is
# against an install: its headers and the shared library, nothing of src/
# (tests/lib/test_example.sh runs it; test_install.sh builds it again
# against the installed litblit.pc)
check_PROGRAMS += examples/render_one
examples_render_one_SOURCES = examples/render_one.c
examples_render_one_CPPFLAGS = -I$(top_srcdir)/include -I$(top_builddir)/include
examples_render_one_LDADD = liblitblit.la
tests_exrgen_SOURCES = tests/exrgen.c tests/exr_write.h
tests_exrgen_CFLAGS = $(AM_CFLAGS) $(EXR_CFLAGS) $(JANSSON_CFLAGS)
tests_exrgen_LDADD = libio.la libcore.la $(PNG_LIBS) $(EXR_LIBS) $(JANSSON_LIBS) \
	$(ANIM_LIBS)
# the core's errors name their field by id; io names it (io/field.h)
unit_tests += tests/unit/test_error
tests_unit_test_error_SOURCES = tests/unit/test_error.c tests/unit/testutil.h
tests_unit_test_error_CFLAGS = $(TEST_CFLAGS)
tests_unit_test_error_LDADD = $(TEST_LIBS)
if HAVE_CMOCKA
check_PROGRAMS += $(unit_tests)
endif
EXTRA_PROGRAMS = tests/bench/bench
EXTRA_PROGRAMS += tests/bench/exmap_bench
tests_bench_exmap_bench_SOURCES = tests/bench/exmap_bench.c tests/bench/stats.h
tests_bench_exmap_bench_LDADD = libcore.la -lm
EXTRA_PROGRAMS += tests/bench/styleblit_bench
tests_bench_styleblit_bench_SOURCES = tests/bench/styleblit_bench.c tests/bench/stats.h
tests_bench_styleblit_bench_CFLAGS = $(AM_CFLAGS) $(PNG_CFLAGS)
tests_bench_styleblit_bench_LDADD = libio.la libcore.la $(PNG_LIBS) -lm
EXTRA_PROGRAMS += tests/bench/kmeans_bench
tests_bench_kmeans_bench_SOURCES = tests/bench/kmeans_bench.c tests/bench/stats.h
tests_bench_kmeans_bench_CFLAGS = $(AM_CFLAGS) $(PNG_CFLAGS)
tests_bench_kmeans_bench_LDADD = libio.la libcore.la $(PNG_LIBS) -lm
tests_bench_bench_SOURCES = tests/bench/bench.c tests/exr_write.h tests/bench/stats.h
tests_bench_bench_CFLAGS = $(AM_CFLAGS) $(PNG_CFLAGS) $(EXR_CFLAGS) $(JANSSON_CFLAGS)
tests_bench_bench_LDADD = libio.la libcore.la $(PNG_LIBS) $(EXR_LIBS) $(JANSSON_LIBS) \
	$(ANIM_LIBS)

tests_unit_test_spec_SOURCES = tests/unit/test_spec.c tests/unit/testutil.h
tests_unit_test_separate_SOURCES = tests/unit/test_separate.c tests/unit/testutil.h
tests_unit_test_lighting_SOURCES = tests/unit/test_lighting.c tests/unit/testutil.h
tests_unit_test_litsphere_SOURCES = tests/unit/test_litsphere.c tests/unit/testutil.h
tests_unit_test_inspect_SOURCES = tests/unit/test_inspect.c tests/unit/testutil.h
tests_unit_test_kmeans_SOURCES = tests/unit/test_kmeans.c tests/unit/testutil.h
tests_unit_test_edits_SOURCES = tests/unit/test_edits.c tests/unit/testutil.h
tests_unit_test_styleblit_SOURCES = tests/unit/test_styleblit.c tests/unit/testutil.h
tests_unit_test_exmap_SOURCES = tests/unit/test_exmap.c tests/unit/testutil.h
tests_unit_test_plan_SOURCES = tests/unit/test_plan.c tests/unit/testutil.h
tests_unit_test_preview_SOURCES = tests/unit/test_preview.c tests/unit/testutil.h
tests_unit_test_sample_SOURCES = tests/unit/test_sample.c tests/unit/testutil.h
tests_unit_test_png_SOURCES = tests/unit/test_png.c tests/unit/testutil.h
tests_unit_test_exr_SOURCES = tests/unit/test_exr.c tests/unit/testutil.h \
	tests/exr_write.h
tests_unit_test_map_SOURCES = tests/unit/test_map.c tests/unit/testutil.h \
	tests/exr_write.h
tests_unit_test_file_SOURCES = tests/unit/test_file.c tests/unit/testutil.h
tests_unit_test_job_SOURCES = tests/unit/test_job.c tests/unit/testutil.h
tests_unit_test_utf8_SOURCES = tests/unit/test_utf8.c tests/unit/testutil.h
tests_unit_test_anim_SOURCES = tests/unit/test_anim.c tests/unit/testutil.h
tests_unit_test_anim_CFLAGS = $(TEST_CFLAGS) $(WEBPDEMUX_CFLAGS)
tests_unit_test_anim_LDADD = $(TEST_LIBS) $(WEBPDEMUX_LIBS)
tests_unit_test_store_SOURCES = tests/unit/test_store.c tests/unit/testutil.h
tests_unit_test_sched_SOURCES = tests/unit/test_sched.c tests/unit/testutil.h
tests_unit_test_store_CFLAGS = $(TEST_CFLAGS) $(SERVER_CFLAGS)
tests_unit_test_sched_CFLAGS = $(TEST_CFLAGS) $(SERVER_CFLAGS)
tests_unit_test_store_LDADD = libserver.la $(TEST_LIBS) $(SERVER_LIBS)
tests_unit_test_sched_LDADD = libserver.la $(TEST_LIBS) $(SERVER_LIBS)
tests_unit_test_spec_CFLAGS = $(TEST_CFLAGS)
tests_unit_test_separate_CFLAGS = $(TEST_CFLAGS)
tests_unit_test_lighting_CFLAGS = $(TEST_CFLAGS)
tests_unit_test_litsphere_CFLAGS = $(TEST_CFLAGS)
tests_unit_test_inspect_CFLAGS = $(TEST_CFLAGS)
tests_unit_test_kmeans_CFLAGS = $(TEST_CFLAGS)
tests_unit_test_edits_CFLAGS = $(TEST_CFLAGS)
tests_unit_test_styleblit_CFLAGS = $(TEST_CFLAGS)
tests_unit_test_exmap_CFLAGS = $(TEST_CFLAGS)
tests_unit_test_plan_CFLAGS = $(TEST_CFLAGS)
tests_unit_test_preview_CFLAGS = $(TEST_CFLAGS)
tests_unit_test_sample_CFLAGS = $(TEST_CFLAGS)
tests_unit_test_png_CFLAGS = $(TEST_CFLAGS)
tests_unit_test_exr_CFLAGS = $(TEST_CFLAGS) $(EXR_CFLAGS)
tests_unit_test_map_CFLAGS = $(TEST_CFLAGS) $(EXR_CFLAGS)
tests_unit_test_file_CFLAGS = $(TEST_CFLAGS)
tests_unit_test_job_CFLAGS = $(TEST_CFLAGS)
tests_unit_test_utf8_CFLAGS = $(TEST_CFLAGS)
tests_unit_test_spec_LDADD = $(TEST_LIBS)
tests_unit_test_separate_LDADD = $(TEST_LIBS)
tests_unit_test_lighting_LDADD = $(TEST_LIBS)
tests_unit_test_litsphere_LDADD = $(TEST_LIBS)
tests_unit_test_inspect_LDADD = $(TEST_LIBS)
tests_unit_test_kmeans_LDADD = $(TEST_LIBS)
tests_unit_test_edits_LDADD = $(TEST_LIBS)
tests_unit_test_styleblit_LDADD = $(TEST_LIBS)
tests_unit_test_exmap_LDADD = $(TEST_LIBS)
tests_unit_test_plan_LDADD = $(TEST_LIBS)
tests_unit_test_preview_LDADD = $(TEST_LIBS)
tests_unit_test_sample_LDADD = $(TEST_LIBS)
tests_unit_test_png_LDADD = $(TEST_LIBS)
tests_unit_test_exr_LDADD = $(TEST_LIBS)
tests_unit_test_map_LDADD = $(TEST_LIBS)
tests_unit_test_file_LDADD = $(TEST_LIBS)
tests_unit_test_job_LDADD = $(TEST_LIBS)
tests_unit_test_utf8_LDADD = $(TEST_LIBS)
tests_unit_test_guide_SOURCES = tests/unit/test_guide.c tests/unit/testutil.h
tests_unit_test_guide_CFLAGS = $(TEST_CFLAGS)
tests_unit_test_guide_LDADD = $(TEST_LIBS)
tests_unit_test_transfer_SOURCES = tests/unit/test_transfer.c tests/unit/testutil.h
tests_unit_test_transfer_CFLAGS = $(TEST_CFLAGS)
tests_unit_test_transfer_LDADD = $(TEST_LIBS)
tests_unit_test_conf_SOURCES = tests/unit/test_conf.c tests/unit/testutil.h
tests_unit_test_conf_CFLAGS = $(TEST_CFLAGS) $(SERVER_CFLAGS)
tests_unit_test_conf_LDADD = libsrvbase.la $(TEST_LIBS) $(INIH_LIBS)

cli_tests = tests/cli/test_cli.sh tests/cli/test_anim.sh tests/cli/test_manifest.sh \
	tests/cli/test_inputs.sh
# EXR files from writers not ours: OpenImageIO's, Blender's
cli_tests += tests/cli/test_exr_foreign.sh tests/cli/test_exr_blender.sh
# the exemplar's own normal map: its formats, refusals and warnings
cli_tests += tests/cli/test_exemplar_inputs.sh
cli_tests += tests/cli/test_exemplar_normals.sh
# the layering: every #include in src/ along an edge doc/hacking.md allows
layer_tests = tests/check_layers.sh
# the public library: its exports, its example against the build tree,
# its API reference against the headers
lib_tests = tests/lib/test_symbols.sh tests/lib/test_example.sh \
	tests/lib/test_apidoc.sh
integration_tests = tests/integration/test_api.py tests/integration/test_security.py \
	tests/integration/test_quota.py tests/integration/test_openapi.py \
	tests/integration/test_preview.py tests/integration/test_export.py \
	tests/integration/test_trust.py tests/integration/test_inputs.py \
	tests/integration/test_owner.py tests/integration/test_upload_verify.py \
	tests/integration/test_deadlines.py tests/integration/test_shares.py \
	tests/integration/test_exr_bombs.py tests/integration/test_cost.py \
	tests/integration/test_vanish.py tests/integration/test_systemd.sh \
	tests/integration/test_probe_log.py \
	tests/integration/test_exemplar_normals.py \
	tests/integration/test_install.sh \
	tests/integration/test_sighup.py \
	tests/integration/test_signals.py \
	tests/integration/test_scripting.py \
	tests/integration/test_webhooks.py \
	tests/integration/test_client.py
# Tests that need the machine to themselves: valgrind runs all of a
# program's threads on one core, and the soak loads the daemon with clients
# on both. `make check` runs them after the parallel part, one at a time
# (make check-alone runs just them; alone_tests= leaves them out).
alone_tests = tests/integration/test_valgrind.sh
# the browser form end to end: chromium + playwright-core (tests/browser)
browser_tests = tests/browser/run.sh
# TypeScript types generated from the served contract with openapi-typescript
# and a strict client type-checked with tsc (tests/types; skipped without
# node or its node_modules, which scripts/run check installs)
types_tests = tests/types/run.sh
# a single-node Slurm cluster on loopback (slurm-wlm and munge: skipped
# without them; scripts/run check installs them)
slurm_tests = tests/farm/test_slurm.sh
# the Blender add-on in Debian's blender (3.4, Cycles on the CPU; skipped
# without it; scripts/run check installs it): world -> view against Blender's own camera-space
# normals, a sphere from six views, headless against litblitd and local
blender_tests = tests/blender/test_blender.sh
# the add-on against a hostile server (issue 23, finding 8)
blender_tests += tests/blender/test_hostile.sh
# painting over a frame: the paint-frame export and rendering with it (issue 25)
blender_tests += tests/blender/test_paint.sh
# the light from a Blender lamp: --light NAME, the panel's lamp picker (issue 26)
blender_tests += tests/blender/test_light.sh
# the result back in Blender: image sequence, VSE, compositor, animation (issue 26)
blender_tests += tests/blender/test_back.sh
# rest coordinates as the surface clusters' positions: --surface (issue 26)
blender_tests += tests/blender/test_rest.sh
# the passes rendered with Eevee (--engine, issue 26)
blender_tests += tests/blender/test_eevee.sh
# the add-on's copy of the Python client is clients/python's (issue 28; no
# Blender needed)
blender_tests += tests/blender/test_vendored.py

# the render-farm templates of etc/farm, checked without farm software
farm_tests = tests/farm/test_templates.sh
# the Debian packages built, linted, installed, run and purged: only with
# LB_INSTALL_PACKAGES=1 (scripts/run check), else skipped
deb_tests = tests/debian/test_packages.sh
full_tests = $(layer_tests) $(lib_tests) $(cli_tests) $(integration_tests) $(browser_tests) $(types_tests) $(slurm_tests) \
	$(farm_tests) $(blender_tests) $(deb_tests)
# the benchmarks' flicker tool (tests/bench/flicker.py) on generated
# sequences whose answer is known
full_tests += tests/bench/test_flicker.py
# the writer of doc/performance.md's bench table (scripts/run bench)
full_tests += tests/bench/test_bench_doc.py
# ./configure --enable-quick-check (make distcheck's): the layering, the
# unit tests, the CLI's own test, the install and the fuzz corpora's
# replay, a few minutes; the full suite is scripts/run check
quick_tests = $(layer_tests) $(lib_tests) tests/cli/test_cli.sh tests/integration/test_install.sh \
	tests/fuzz/replay.sh
TEST_EXTENSIONS = .sh .py
PY_LOG_COMPILER = python3
if HAVE_CMOCKA
full_tests += $(unit_tests)
quick_tests += $(unit_tests)
endif
if QUICK_CHECK
TESTS = $(quick_tests)
alone_run =
else
TESTS = $(full_tests)
alone_run = $(alone_tests)
endif
AM_DISTCHECK_CONFIGURE_FLAGS = --enable-quick-check
AM_TESTS_ENVIRONMENT = \
	LITBLIT=$(abs_top_builddir)/litblit; export LITBLIT; \
	LITBLITD=$(abs_top_builddir)/litblitd; export LITBLITD; \
	EXRGEN=$(abs_top_builddir)/tests/exrgen; export EXRGEN; \
	top_srcdir=$(abs_top_srcdir); export top_srcdir; \
	LB_INSTALL_DIRS='sbindir=$(sbindir) bindir=$(bindir) libdir=$(libdir) includedir=$(includedir) sysconfdir=$(sysconfdir) localstatedir=$(localstatedir) pkgdatadir=$(pkgdatadir) docdir=$(docdir) man8dir=$(man8dir) systemdunitdir=$(systemdunitdir)'; \
	export LB_INSTALL_DIRS; LB_MAKE='$(MAKE)'; export LB_MAKE;

EXTRA_DIST += $(layer_tests) $(lib_tests) scripts/apidoc.py \
	scripts/litblit-map.sh
EXTRA_DIST += $(cli_tests) tests/cli/check_anim.py tests/cli/harness.sh tests/cli/inputs_gen.py tests/rm_rf.h tests/pngdiff.py $(integration_tests) $(alone_tests) \
	$(slurm_tests)
EXTRA_DIST += $(farm_tests) $(deb_tests) debian/changelog debian/control \
	debian/copyright debian/rules debian/source/format debian/litblit.install \
	debian/litblitd.install debian/litblit-blender.install \
	debian/liblitblit0.install debian/liblitblit-dev.install \
	debian/liblitblit0.symbols
EXTRA_DIST += tests/cli/exr_foreign.py tests/cli/exr_blender_scene.py tests/cli/exr_env.sh
EXTRA_DIST += $(blender_tests) tests/blender/scene.py tests/blender/check.py \
	tests/blender/lbimg.py tests/blender/restore.py tests/blender/addon.py \
	tests/blender/ui.py tests/blender/hostile.py tests/blender/blender_env.sh
EXTRA_DIST += tests/blender/paint_check.py tests/blender/paint_ui.py
EXTRA_DIST += tests/blender/back_check.py tests/blender/back_ui.py
EXTRA_DIST += tests/blender/rest_check.py
EXTRA_DIST += tests/integration/lbtest.py tests/integration/oas-3.1-schema.json
EXTRA_DIST += tests/bench/test_flicker.py tests/bench/flicker.py tests/bench/test_bench_doc.py
EXTRA_DIST += scripts/openapi2c.py
# the Python client (issue 28): pip install ./clients/python
EXTRA_DIST += clients/python/pyproject.toml clients/python/README.md \
	clients/python/litblit_client/__init__.py \
	clients/python/litblit_client/__main__.py \
	clients/python/litblit_client/client.py scripts/vendor_client.py
EXTRA_DIST += $(browser_tests) tests/browser/form.test.mjs tests/browser/gizmo.test.mjs \
	tests/browser/artist.test.mjs tests/browser/harness.mjs \
	tests/browser/package.json tests/browser/package-lock.json
EXTRA_DIST += $(types_tests) tests/types/client.ts \
	tests/types/package.json tests/types/package-lock.json
# what the README and the docs name: the one entry point, the API's
# reference, the figures; and the benchmarks' scripts
EXTRA_DIST += scripts/run
EXTRA_DIST += tests/bench/benchdata.py tests/bench/coherence.py \
	tests/bench/cost.py tests/bench/export.py tests/bench/paint_over.py \
	tests/bench/preview.py tests/bench/propagate.py tests/bench/daemon.py \
	tests/bench/bench_doc.py tests/bench/octave.py
# what the tests leave that automake does not know: the alone tests' suite
# log and their logs (check-alone runs them with a TESTS of its own) and
# the fuzz corpora's replay output
CLEANFILES += tests/alone-suite.log \
	$(alone_tests:.sh=.log) $(alone_tests:.sh=.trs) \
	tests/fuzz/fuzz_png.replay.out tests/fuzz/fuzz_exr.replay.out \
	tests/fuzz/fuzz_job.replay.out tests/fuzz/fuzz_http.replay.out \
	tests/fuzz/fuzz_multipart.replay.out

# the browser test's screenshots and downloads (and the npm copy older
# versions made in the build dir)
clean-local:
	rm -rf tests/browser/out tests/browser/npm

# Hardening (issue 6): fuzz targets with their corpora, fault-injection
# tests, the soak. Each fragment adds to check_PROGRAMS, TESTS, EXTRA_DIST.
include tests/fuzz/fuzz.mk
include tests/fault/fault.mk
include tests/soak/soak.mk

# What scripts/run check runs again in the sanitizer builds: the unit,
# CLI, integration, fault and fuzz-replay tests (not the browser, farm and
# soak tests, and not valgrind, which can't run a sanitized program).
sanitizer_tests = $(unit_tests) $(cli_tests) tests/lib/test_example.sh \
	tests/integration/test_api.py \
	tests/integration/test_export.py tests/integration/test_trust.py \
	tests/integration/test_exemplar_normals.py \
	tests/integration/test_sighup.py \
	tests/integration/test_scripting.py tests/integration/test_webhooks.py \
	$(fault_tests) $(fuzz_tests)
check-sanitizer:
	$(MAKE) $(AM_MAKEFLAGS) check TESTS="$(sanitizer_tests)" alone_tests=
.PHONY: check-sanitizer

# The alone tests after the parallel ones (check-local waits for
# check-TESTS), each on its own (-j1), with a suite log of their own.
check-local: check-TESTS
	@if test -n "$(alone_run)"; then \
	  $(MAKE) $(AM_MAKEFLAGS) check-alone; fi
check-alone: $(check_PROGRAMS) all
	$(MAKE) $(AM_MAKEFLAGS) -j1 check-TESTS TESTS="$(alone_tests)" \
	  TEST_SUITE_LOG=tests/alone-suite.log
.PHONY: check-alone

bench: tests/bench/bench$(EXEEXT)
	./tests/bench/bench$(EXEEXT) $(BENCH_ARGS)
.PHONY: bench
