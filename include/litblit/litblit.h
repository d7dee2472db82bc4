/* liblitblit: the litblit renderer as a C library.
 *
 * litblit transfers a painted lit sphere (the exemplar) onto a character
 * given as normal maps, frame by frame, following "Lighting-aware
 * stylised animation": the painting's base colour is looked up by each
 * pixel's normal, its brush-stroke detail is copied in patches chosen by
 * a clustering of the normals, and the light moves because the normals
 * are rotated. The litblit command and the litblitd daemon are built on
 * this library and render the same bytes.
 *
 * A program includes this one header and links with
 * `pkg-config --cflags --libs litblit`. The calls, in the order a program
 * makes them:
 *
 *   lb_exemplar_load    the painting (PNG; or from memory or RGBA pixels)
 *   lb_normals_load     a normal map (PNG or OpenEXR; or from memory)
 *   lb_settings_new     every setting at its default; lb_settings_set
 *                       changes one by its job-document key ("params.k")
 *   lb_renderer_new     prepares the job once (the exemplar's separation,
 *                       the map's clustering)
 *   lb_renderer_render  renders frame N into the caller's RGBA buffer
 *
 * Every call that can fail takes an lb_report, which says what went wrong
 * (a status and a message that names the problem) and collects warnings;
 * see litblit/report.h.
 *
 * Thread safety. The library has no global state. Objects are not locked:
 * one thread at a time may change an object, while any number of threads
 * may read it. A renderer, once made, is only read: lb_renderer_render may
 * run on many threads at once on one renderer (each with its own
 * lb_report and buffer), and a frame's bytes depend only on the renderer
 * and the frame number, never on the threads. An lb_report belongs to
 * one thread at a time.
 *
 * Memory. Each object is freed by its own _free call; NULL is accepted
 * by every _free. Strings the library returns point into the object they
 * came from and last as long as it does (unless a call says otherwise).
 *
 * Versions. The library follows its soname (liblitblit.so.0): a program
 * built against 0.x runs with any later 0.y. Its exported symbols carry
 * the version node LITBLIT_0; the node LITBLIT_PRIVATE holds calls for
 * litblit's own programs only, changes with every release, and is not
 * for other programs. */
#ifndef LITBLIT_H
#define LITBLIT_H

#include <litblit/version.h>
#include <litblit/report.h>
#include <litblit/inputs.h>
#include <litblit/settings.h>
#include <litblit/renderer.h>

#endif
