/* Your own mesh for the examples: load an OBJ file, open what its geometry closes (a mouth or
 * eyes bridged by polygons), rig it from its landmarks, with the built-in expressions and, when
 * asked, the default visemes. Messages go to stderr under the program's name; the rig's
 * report goes to stdout. */
#ifndef OWN_MESH_H
#define OWN_MESH_H

#include <facemuscle/facemuscle.h>

/* landmarks: a landmarks JSON file, or "mediapipe" for a MediaPipe Face Mesh. phonemes may be
 * NULL (not made). Returns 0, or 1 after a message with nothing left to destroy. On success
 * destroy *phonemes and *expressions before *rig. */
int own_mesh_rig(const char *program, const char *mesh_path, const char *landmarks, fm_rig **rig,
                 fm_expressions **expressions, fm_phonemes **phonemes);

#endif
