/* libfacemuscle: pseudo-muscle facial animation for polygon meshes.
 *
 * The one public header. C99, also valid C++; includes only <stddef.h> and <stdint.h>.
 * Everything it declares is API; nothing else is exported from the library.
 *
 * Stability. While the major version is 0, each minor release (0.2, 0.3, ...) may change the
 * API and the ABI; the shared library's SONAME is then libfacemuscle.so.0.MINOR, so a program
 * never loads a minor release it was not built for, and patch releases keep the ABI. From 1.0
 * on, semantic versioning: the SONAME is the major version, minor releases only add. Every
 * change of the exported set or of a public struct comes with a version bump (a baseline of
 * the ABI is checked in the project's tests). Functions in the FM_EXPERIMENTAL blocks may change
 * or go in any minor release, also after 1.0; they are declared only when FM_EXPERIMENTAL is
 * defined before this header is included. Everything else is the stable API.
 *
 * Conventions used by every function below:
 *  - Results are fm_result: FM_OK (0) or a negative FM_ERR_* code (FM_RESULT_TABLE). Codes are
 *    pinned and never reused.
 *  - Functions that create, load or change an object take an optional fm_error *err (may be
 *    NULL); on failure it receives the code and a message that says what was wrong and where:
 *    it starts with the function called ("fm_face_create: ...") or, for a file, with its path
 *    ("path:line:column: ..."). A failed call changes nothing: a failed create or load returns
 *    no object (*out is set to NULL) and leaks nothing.
 *  - Queries of an object (fm_X_get_info, fm_X_get_*, fm_X_find*) are pure lookups: they return
 *    FM_OK, FM_ERR_INVALID_ARG (a NULL argument or a struct_size under 4), FM_ERR_INDEX_RANGE
 *    or FM_ERR_NOT_FOUND, take no fm_error, never allocate and are thread-safe while no thread
 *    changes or destroys the object. The vocabulary's lookups (fm_phoneme_*, fm_viseme_*) read
 *    fixed tables: the name getters return NULL for a bad id, the finders take an fm_error to
 *    quote the symbol that was not found.
 *  - Per-frame calls (the evaluate functions, fm_face_get_activations, fm_mesh_get_positions,
 *    fm_mesh_compute_normals) return a bare code and take no fm_error, so that a frame never
 *    formats text: FM_ERR_INVALID_ARG there is a NULL pointer or a count other than the one
 *    their comment names.
 *  - fm_X_destroy(NULL) is a no-op. Destroying an object must not overlap any other use of it
 *    (or of an object that references it), on any thread.
 *  - Ownership, one rule: an object references the objects it is built from (never copies or
 *    owns them), so they must outlive it. What a function builds for itself belongs to the
 *    object it returns and is destroyed with it: the default rig's mesh and muscle layer, and
 *    the rig, expressions and visemes of a face created without a rig.
 *  - Allocation, one way: every creating function's descriptor has an `allocator` field
 *    (NULL: malloc/free); objects a function builds for itself use the same allocator.
 *  - Descriptors (fm_X_desc) carry their size in their first field. NULL for a descriptor means
 *    all defaults. Fill one with fm_X_desc_default() first, which sets struct_size to the
 *    sizeof this header declares. Descriptors grow compatibly: the library reads the fields
 *    that lie wholly inside struct_size (rounded down to a multiple of the pointer size); every
 *    field past it takes its default, so a program built against an older header keeps
 *    working. A struct_size under 4 is FM_ERR_INVALID_ARG, and so is one larger than the
 *    library's own when any of the bytes it does not know is non-zero (a program built against
 *    a newer header that sets a field this library lacks). In an array of descriptors every
 *    element carries the first one's struct_size, which is also the array's stride. So that
 *    this works, such structs have no tail padding (the ABI test checks it): a field added
 *    later always makes sizeof grow.
 *  - Structs a query fills (fm_X_info, a descriptor filled by fm_X_get_*) carry struct_size
 *    too: set it before the call (`fm_mesh_info info = {.struct_size = sizeof info};`, in C++
 *    `info.struct_size = sizeof info;`, or with the type's _default()); the library writes at
 *    most struct_size bytes and keeps struct_size as it is.
 *  - Plain records (fm_error, fm_allocator, fm_vertex_group_desc, fm_landmark_desc,
 *    fm_timed_phoneme) have no struct_size; their layout is fixed within a major version.
 *  - Every _default() initialiser, fm_result_string and the version functions are thread-safe
 *    and never allocate.
 *  - Loaders and writers ignore the locale (numbers always use '.'), but do not call setlocale
 *    in another thread while one runs.
 *  - docs/using.md gathers every ownership and threading rule in one place.
 *  - Coordinates: +Y up, +Z towards the viewer, so the subject's left is +X. Units are the mesh's.
 *  - Position buffers belong to the caller and take a byte stride: vertex i's x, y, z floats are
 *    at (char *)buffer + i * stride, so positions can go straight into an interleaved vertex
 *    buffer. The stride must be >= 12 and a multiple of 4 (else FM_ERR_BAD_STRIDE), and the
 *    buffer 4-byte aligned (else FM_ERR_MISALIGNED).
 *  - Meshes, muscle layers and rigs are immutable once created: any number of threads may use
 *    one at once. Evaluation never allocates, locks or touches global state. */
#ifndef FACEMUSCLE_H
#define FACEMUSCLE_H

#include <stddef.h>
#include <stdint.h>

#define FM_VERSION_MAJOR 0
#define FM_VERSION_MINOR 7
#define FM_VERSION_PATCH 0
/* major * 10000 + minor * 100 + patch */
#define FM_VERSION_NUMBER (FM_VERSION_MAJOR * 10000 + FM_VERSION_MINOR * 100 + FM_VERSION_PATCH)
#define FM_VERSION_STRING "0.7.0"

/* FM_API marks the exported functions. Define it before including this header to override it
 * (an amalgamated or custom build); by default it exports from the shared library's own build
 * (FM_SHARED_BUILD) and, on Windows, imports into programs that define FM_SHARED. */
#ifndef FM_API
#if defined(_WIN32) && defined(FM_SHARED_BUILD)
#define FM_API __declspec(dllexport)
#elif defined(_WIN32) && defined(FM_SHARED)
#define FM_API __declspec(dllimport)
#elif defined(__GNUC__) && defined(FM_SHARED_BUILD)
#define FM_API __attribute__((visibility("default")))
#else
#define FM_API
#endif
#endif

/* FM_DEPRECATED(message) marks a declaration that a later release removes: the compiler warns
 * where it is used. Define it empty before including this header to silence the warnings. */
#ifndef FM_DEPRECATED
#if defined(__GNUC__) || defined(__clang__)
#define FM_DEPRECATED(message) __attribute__((deprecated(message)))
#elif defined(_MSC_VER)
#define FM_DEPRECATED(message) __declspec(deprecated(message))
#else
#define FM_DEPRECATED(message)
#endif
#endif

#ifdef __cplusplus
extern "C" {
#endif

/* ---------------------------------------------------------------------------------------------
 * Results, errors, version */

typedef int32_t fm_result;

/* Every result: its name, its pinned value and the text fm_result_string gives. One table, so
 * the enum, the strings and the Python package's error classes cannot disagree. */
#define FM_RESULT_TABLE(X)                                                                     \
    X(FM_OK, 0, "success")                                                                     \
    X(FM_ERR_INVALID_ARG, -1, "invalid argument")       /* NULL, bad enum, count or name */    \
    X(FM_ERR_OUT_OF_MEMORY, -2, "out of memory")        /* the allocator returned NULL */      \
    X(FM_ERR_IO, -3, "input/output error")              /* a file could not be read/written */ \
    X(FM_ERR_PARSE, -4, "parse error")                  /* a file's text is not of its form */ \
    X(FM_ERR_NO_VERTICES, -5, "mesh has no vertices")                                          \
    X(FM_ERR_INDEX_RANGE, -6, "index out of range")     /* e.g. a vertex index >= the count */ \
    X(FM_ERR_DEGENERATE, -7, "degenerate polygon")      /* fewer than 3 distinct vertices */   \
    X(FM_ERR_NOT_FINITE, -8, "value is NaN or infinite")                                       \
    X(FM_ERR_BAD_STRIDE, -9, "bad stride")              /* under 12 or not a multiple of 4 */  \
    X(FM_ERR_NOT_FOUND, -10, "not found")               /* no item of that name */             \
    X(FM_ERR_DUPLICATE_NAME, -11, "duplicate name")     /* two items of one kind, one name */  \
    X(FM_ERR_RANGE, -12, "value out of range")          /* a parameter outside its range */    \
    X(FM_ERR_TOO_LARGE, -13, "too large")               /* beyond what the library supports */ \
    X(FM_ERR_MISALIGNED, -14, "buffer not 4-byte aligned")                                    \
    X(FM_ERR_UNSUPPORTED, -15, "not supported")       /* a file uses a feature not read, named */

#define FM_RESULT_ENUM_ITEM_(name, value, text) name = value,
enum fm_result_code { FM_RESULT_TABLE(FM_RESULT_ENUM_ITEM_) };
#undef FM_RESULT_ENUM_ITEM_

/* The text of the table ("invalid argument"); "unknown result code" for any other value.
 * Static, never NULL. */
FM_API const char *fm_result_string(fm_result result);

#define FM_ERROR_MESSAGE_SIZE 512

/* Where a function reports why it failed. Caller-owned; may live on the stack.
 * On success the function sets code to FM_OK and message to "". line and column are 1-based
 * positions in the input for parse errors, 0 otherwise. */
typedef struct fm_error {
    fm_result code;
    uint32_t line;
    uint32_t column;
    char message[FM_ERROR_MESSAGE_SIZE];
} fm_error;

/* FM_VERSION_NUMBER and FM_VERSION_STRING of the library actually linked. */
FM_API uint32_t fm_version_number(void);
FM_API const char *fm_version_string(void);

/* ---------------------------------------------------------------------------------------------
 * Allocation hooks: every object is allocated through the allocator given when it is created,
 * or through malloc/free when none is given. alloc must return memory aligned to `alignment`
 * (a power of two, at most 64) or NULL; free receives the size that was asked for. Both hooks
 * must be set: an allocator with either one NULL counts as none (malloc/free). The hooks
 * must stay callable until the object is destroyed, and be thread-safe when objects using
 * them are shared by threads or are created, grown or destroyed on several threads. The
 * library never calls them during evaluation. */
typedef struct fm_allocator {
    void *user;
    void *(*alloc)(void *user, size_t size, size_t alignment);
    void (*free)(void *user, void *ptr, size_t size);
} fm_allocator;

/* ---------------------------------------------------------------------------------------------
 * Mesh: rest positions, polygons, optional per-corner UVs, named vertex groups and landmarks.
 * Everything is copied in at creation; the mesh never changes afterwards. */

typedef struct fm_mesh fm_mesh;

/* A named set of vertices, optionally weighted (weights in [0, 1]; NULL means all 1).
 * Vertices may be given in any order; a vertex listed twice is an error. */
typedef struct fm_vertex_group_desc {
    const char *name;
    const uint32_t *vertices;
    const float *weights;
    uint32_t count;
} fm_vertex_group_desc;

/* A named vertex: a point of the face that later layers can rely on (mouth_corner_l, ...). */
typedef struct fm_landmark_desc {
    const char *name;
    uint32_t vertex;
} fm_landmark_desc;

typedef struct fm_mesh_desc {
    uint32_t struct_size; /* sizeof(fm_mesh_desc) */
    uint32_t vertex_count;
    const float *positions;   /* x, y, z of vertex i at (char *)positions + i * stride */
    uint32_t position_stride; /* bytes; >= 12, multiple of 4 */
    uint32_t polygon_count;
    const uint32_t *polygon_sizes; /* corners per polygon (>= 3); NULL: all triangles */
    const uint32_t *indices;       /* the polygons' vertex indices, one polygon after another */
    uint32_t index_count;          /* sum of polygon_sizes (3 * polygon_count for triangles) */
    const float *corner_uvs;       /* optional: u, v per corner (index_count pairs) */
    const fm_vertex_group_desc *groups;
    uint32_t group_count;
    const fm_landmark_desc *landmarks;
    uint32_t landmark_count;
    const fm_allocator *allocator; /* optional; copied */
} fm_mesh_desc;

/* Fills *desc with an empty descriptor (struct_size set, everything else zero/NULL,
 * position_stride 12). */
FM_API void fm_mesh_desc_default(fm_mesh_desc *desc);

/* Creates a mesh from caller arrays, which are copied. polygon_count may be 0 (loose points:
 * muscles act on vertices, not on faces). desc NULL is the empty descriptor:
 * FM_ERR_NO_VERTICES.
 * Returns FM_OK, or: FM_ERR_INVALID_ARG (NULL pointers, struct_size, index_count not matching
 * polygon_sizes, bad group or landmark), FM_ERR_NO_VERTICES, FM_ERR_BAD_STRIDE,
 * FM_ERR_MISALIGNED (an array not aligned to its element type), FM_ERR_NOT_FINITE (coordinate,
 * UV or group weight), FM_ERR_RANGE (a group weight outside [0, 1]), FM_ERR_INDEX_RANGE,
 * FM_ERR_DEGENERATE (a polygon with fewer than 3 distinct vertices), FM_ERR_DUPLICATE_NAME
 * (groups or landmarks), FM_ERR_TOO_LARGE, FM_ERR_OUT_OF_MEMORY. On failure *out_mesh is NULL
 * and err says which element is at fault. Thread-safe. Allocates: the mesh. */
FM_API fm_result fm_mesh_create(const fm_mesh_desc *desc, fm_mesh **out_mesh, fm_error *err);

/* Destroys the mesh. Any muscle layer built over it must be destroyed first. */
FM_API void fm_mesh_destroy(fm_mesh *mesh);

/* What a mesh holds. The arrays point into the mesh and stay valid until it is destroyed. */
typedef struct fm_mesh_info {
    uint32_t struct_size; /* set by the caller: sizeof(fm_mesh_info) */
    uint32_t vertex_count;
    uint32_t polygon_count;
    uint32_t index_count;
    uint32_t group_count;
    uint32_t landmark_count;
    float bounds_min[3]; /* axis-aligned box of the rest positions */
    float bounds_max[3];
    const uint32_t *indices;       /* index_count vertex indices, one polygon after another */
    const uint32_t *polygon_first; /* polygon_count + 1 offsets into indices: polygon p has the
                                      corners [polygon_first[p], polygon_first[p + 1]) */
    const float *corner_uvs;       /* u, v per corner (index_count pairs), or NULL: no UVs */
    /* For a mesh whose mouth or eyes fm_mesh_prepare cut open: vertex_count entries, the input
     * vertex each vertex copies (vertex i < the input's count is itself, the cut lips' and lids'
     * copies follow). NULL for every other mesh. */
    const uint32_t *vertex_source;
} fm_mesh_info;

/* Fills *info (set info->struct_size first). A query: FM_OK or FM_ERR_INVALID_ARG. */
FM_API fm_result fm_mesh_get_info(const fm_mesh *mesh, fm_mesh_info *info);

/* Copies rest positions into out (x, y, z at out + i * stride) for every vertex.
 * Returns FM_OK, FM_ERR_INVALID_ARG, FM_ERR_BAD_STRIDE or FM_ERR_MISALIGNED (nothing written).
 * Thread-safe. Allocates: never. */
FM_API fm_result fm_mesh_get_positions(const fm_mesh *mesh, float *out, uint32_t stride);

/* Area-weighted vertex normals of the mesh posed at `positions` (x, y, z at
 * positions + i * position_stride; NULL means the rest pose), written as unit x, y, z floats at
 * out + i * out_stride. Each polygon adds its Newell normal (length = twice its area) to its
 * corners; a vertex whose sum is zero gets (0, 0, 0). out may be the same buffer as positions
 * only if the normals sit at a different offset in it.
 * Returns FM_OK, FM_ERR_INVALID_ARG, FM_ERR_BAD_STRIDE or FM_ERR_MISALIGNED (nothing written).
 * Thread-safe. Allocates: never. */
FM_API fm_result fm_mesh_compute_normals(const fm_mesh *mesh, const float *positions,
                                         uint32_t position_stride, float *out, uint32_t out_stride);

/* The same for the vertices [begin, end) only, so that a job system can split one mesh over
 * threads: each vertex's normal is gathered from the polygons around it (the mesh keeps that
 * adjacency), in the same order as the whole form sums them, so disjoint ranges that cover the
 * mesh give exactly fm_mesh_compute_normals' result. out still points at vertex 0's slot; only
 * the slots of [begin, end) are written. Errors as above, plus FM_ERR_INDEX_RANGE (begin > end
 * or end > vertex count). Thread-safe. Allocates: never. */
FM_API fm_result fm_mesh_compute_normals_range(const fm_mesh *mesh, const float *positions,
                                               uint32_t position_stride, uint32_t begin,
                                               uint32_t end, float *out, uint32_t out_stride);

/* Vertex group `group` (0 .. group_count - 1): its name, its vertices sorted ascending and
 * their weights (1.0 where none were given), pointing into the mesh (a plain record: no
 * struct_size to set). fm_mesh_find_group gives
 * the index of a name. Queries: FM_OK, FM_ERR_INVALID_ARG, FM_ERR_INDEX_RANGE or
 * FM_ERR_NOT_FOUND. */
FM_API fm_result fm_mesh_get_group(const fm_mesh *mesh, uint32_t group, fm_vertex_group_desc *out);
FM_API fm_result fm_mesh_find_group(const fm_mesh *mesh, const char *name, uint32_t *out_index);

/* Landmark `landmark` (0 .. landmark_count - 1): its name (pointing into the mesh) and vertex.
 * fm_mesh_find_landmark gives the vertex of a name directly. Queries, as above. */
FM_API fm_result fm_mesh_get_landmark(const fm_mesh *mesh, uint32_t landmark,
                                      fm_landmark_desc *out);
FM_API fm_result fm_mesh_find_landmark(const fm_mesh *mesh, const char *name, uint32_t *out_vertex);

/* ---------------------------------------------------------------------------------------------
 * Your own mesh: landmark tables of well-known topologies, and preparing a mesh for rigging.
 *
 * Landmarks name the points of a face that the rig is placed from (docs/manual.md, "Rigging your
 * own mesh", defines each): mouth_corner_l/_r, lip_upper_mid, lip_lower_mid, nose_tip, chin,
 * eye_inner_l/_r, eye_outer_l/_r, eyelid_upper_mid_l/_r, eyelid_lower_mid_l/_r (required), and
 * eye_centre_l/_r, brow_inner_l/_r, brow_outer_l/_r, nose_bridge, forehead (inferred when
 * missing). _l is the subject's left. A landmarks file is JSON: {"landmarks": {"name": vertex,
 * ...}}, other members ignored; wherever a descriptor takes landmarks_path, the file is read
 * first and the descriptor's own landmarks then add to it or replace its entries by name. */

/* The landmark table of a well-known mesh topology: "mediapipe" (MediaPipe Face Mesh, 468
 * vertices, or 478 with the iris points, which then give eye_centre_l/_r). *out points at a
 * static table, valid for the program's life.
 * Returns FM_OK, FM_ERR_INVALID_ARG (NULL) or FM_ERR_NOT_FOUND (an unknown topology, or a vertex
 * count it does not have). Thread-safe. Allocates: never. */
FM_API fm_result fm_known_landmarks(const char *topology, uint32_t vertex_count,
                                    const fm_landmark_desc **out, uint32_t *out_count);

enum {
    FM_PREPARE_MOUTH = 1u << 0, /* open a mouth closed by geometry */
    FM_PREPARE_EYES = 1u << 1   /* open eyes closed by geometry */
};

typedef struct fm_mesh_prepare_desc {
    uint32_t struct_size;              /* sizeof(fm_mesh_prepare_desc) */
    uint32_t flags;                    /* FM_PREPARE_*; 0: both */
    const fm_landmark_desc *landmarks; /* add to or replace the mesh's own, by name */
    uint32_t landmark_count;
    uint32_t reserved; /* 0 */
    const char *landmarks_path;    /* optional landmarks file, read before `landmarks` */
    const fm_allocator *allocator; /* optional; becomes the new mesh's allocator */
} fm_mesh_prepare_desc;

/* Fills *desc with defaults (struct_size set, both flags, no landmarks). Thread-safe. */
FM_API void fm_mesh_prepare_desc_default(fm_mesh_prepare_desc *desc);

/* What fm_mesh_prepare did. */
typedef struct fm_mesh_prepare_info {
    uint32_t struct_size;             /* set by the caller: sizeof(fm_mesh_prepare_info) */
    uint32_t mouth_polygons_removed;  /* polygons bridging the lips */
    uint32_t eye_polygons_removed[2]; /* polygons inside the left, right lid contour */
    uint32_t vertices_added;          /* copies made where a lip or lid line was cut */
} fm_mesh_prepare_info;

/* A copy of `mesh` made ready for rigging, its mouth and eyes opened:
 *  - polygons that bridge an open slit (crossing the lip line from one mouth corner through the
 *    lip mids to the other, or inside the contour of the lid margins) are removed, as scans and
 *    the MediaPipe mesh have them;
 *  - a slit closed as one sheet (the lip or lid mids the same vertex, or neighbours along the
 *    line) is cut along its line, the shortest edge path from corner to corner through the
 *    mids: each vertex of the line strictly between the corners that has polygons above and
 *    below it gets a copy, which the polygons below take. The copies are appended (vertex i of
 *    `mesh` stays vertex i) with their source's position, groups and weights; the lower mid
 *    landmark (lip_lower_mid, eyelid_lower_mid_<side>) moves to its vertex's copy, and
 *    fm_mesh_info.vertex_source maps every vertex to the input vertex it copies.
 * Otherwise vertex ids are kept: vertex i of the copy is vertex i of `mesh`, with its groups,
 * and the copy's landmarks are the merged ones. A mesh with open lips and eyes comes back with
 * nothing removed or cut.
 * info may be NULL. Returns FM_OK, or FM_ERR_INVALID_ARG (NULL, struct_size, flags),
 * FM_ERR_NOT_FOUND (a landmark the preparation needs), FM_ERR_IO / FM_ERR_PARSE (the landmarks
 * file, "path:line:column: ..."), FM_ERR_INDEX_RANGE (a landmark's vertex),
 * FM_ERR_DUPLICATE_NAME (a name twice in one file or in `landmarks`), FM_ERR_DEGENERATE
 * (landmarks that cannot be a face, or nothing left), FM_ERR_TOO_LARGE or
 * FM_ERR_OUT_OF_MEMORY; on failure *out is NULL. Thread-safe. Allocates: the new mesh. */
FM_API fm_result fm_mesh_prepare(const fm_mesh *mesh, const fm_mesh_prepare_desc *desc,
                                 fm_mesh **out, fm_mesh_prepare_info *info, fm_error *err);

/* ---------------------------------------------------------------------------------------------
 * Wavefront OBJ.
 * Reads v (x y z, then an optional w or r g b [a] vertex colours, both ignored), vt, vn and f
 * in the forms v, v/vt, v//vn and v/vt/vn, with negative (relative) indices; polygons of any
 * size; comments and blank lines. vt takes u [v [w]] (v defaults to 0, w is ignored).
 * o and g lines name vertex groups: every vertex used by a face after them belongs to the named
 * group(s). s, usemtl, mtllib, l and p lines are accepted and ignored, as are vn normals (the
 * library computes its own). UVs are kept per corner when every face gives them.
 * Vertices that no face uses are kept. */

/* max_file_bytes: the largest file fm_obj_load reads; 0 means the default, 256 MiB. A larger
 * file fails with FM_ERR_TOO_LARGE before it is read; a path that is not a regular file (a
 * directory, FIFO, socket or device) fails with FM_ERR_IO. fm_obj_parse ignores it. */
typedef struct fm_obj_read_desc {
    uint32_t struct_size;          /* sizeof(fm_obj_read_desc) */
    const fm_allocator *allocator; /* optional; becomes the mesh's allocator */
    uint64_t max_file_bytes;       /* 0: the default limit, 256 MiB */
} fm_obj_read_desc;

FM_API void fm_obj_read_desc_default(fm_obj_read_desc *desc);

/* Loads an OBJ file. desc may be NULL for defaults. Text that is not OBJ at all is told apart
 * from a broken OBJ file: "path:line:column: does not look like a Wavefront OBJ file: first
 * line starts with 'vtk'" (the first line with data, comments aside; or: it has a NUL byte).
 * Returns FM_OK, FM_ERR_IO, FM_ERR_PARSE ("path:line:column: expected ..., found ..."), any
 * error of fm_mesh_create (with the line of the face at fault), FM_ERR_OUT_OF_MEMORY.
 * On failure *out_mesh is NULL. Thread-safe. */
FM_API fm_result fm_obj_load(const char *path, const fm_obj_read_desc *desc, fm_mesh **out_mesh,
                             fm_error *err);

/* The same from memory: `size` bytes of text (no terminator needed). `name` is used in
 * messages in place of a path (NULL: "<memory>"). */
FM_API fm_result fm_obj_parse(const char *text, size_t size, const char *name,
                              const fm_obj_read_desc *desc, fm_mesh **out_mesh, fm_error *err);

/* A sink for written text: returns 0 on success, non-zero to stop the writer with FM_ERR_IO. */
typedef int32_t (*fm_write_fn)(void *user, const void *data, size_t size);

/* Writes the mesh as OBJ with the given positions (NULL: the rest pose) and the mesh's own
 * polygons and UVs. Numbers are written with 9 significant digits, so reading the file back
 * gives the same floats bit for bit. Vertex groups and landmarks are not written.
 * Returns FM_OK, FM_ERR_INVALID_ARG, FM_ERR_BAD_STRIDE, FM_ERR_MISALIGNED, FM_ERR_NOT_FINITE
 * (a position) or FM_ERR_IO. Thread-safe. Allocates: never. */
FM_API fm_result fm_obj_write(const fm_mesh *mesh, const float *positions, uint32_t stride,
                              fm_write_fn write, void *user, fm_error *err);
/* The same into a file at `path`, all or nothing. The text goes to a new file beside the target
 * ("target.XXXXXX", made as fopen makes files: 0666 less the umask), which is synced to disk
 * and renamed over the target, and the folder is synced; an existing file's permission bits
 * (and owner, where allowed) are kept. The target is `path` with its symbolic links followed:
 * a link stays a link and leads to the new file; a dangling link gets the file it names. A
 * failed save returns FM_ERR_IO ("path: ...: why") with any earlier file exactly as it was and
 * no temporary file left; when no temporary file can be made beside the target (no room for its
 * name in PATH_MAX or NAME_MAX, a folder that takes no new file) the save fails before
 * anything is written. A device or a pipe is written in place (a pipe nobody reads fails at
 * once). Thread-safe. Allocates: nothing through the allocators (the C library's FILE aside). */
FM_API fm_result fm_obj_save(const fm_mesh *mesh, const float *positions, uint32_t stride,
                             const char *path, fm_error *err);

/* ---------------------------------------------------------------------------------------------
 * Muscle layer: muscles bound to a mesh. Built once, immutable afterwards. Each muscle is one
 * activation channel. */

typedef struct fm_muscles fm_muscles;

typedef enum fm_muscle_kind {
    FM_MUSCLE_NONE = 0,
    /* Formula 2 of the 1995 design: P' = P + w(d) (Pd - Po) t, d = |Po - P|,
     * w(d) = (1 + cos(pi d / R)) / 2 for d < R, 0 for d >= R. */
    FM_MUSCLE_LINEAR = 1,
    /* Formula 1: P' = P + (Pd - P) t / (|Po - P| + 1), for d < R (hard cut at R). */
    FM_MUSCLE_PINCH = 2,
    /* Formula 3: P' = P + w(d) K * (Pd - P) t, K per axis; positive K contracts toward Pd. */
    FM_MUSCLE_SPHINCTER = 3,
    /* Waters' linear muscle as geoface implements it: head = origin, tail = target,
     * fall_start, fall_end, zone_degrees. */
    FM_MUSCLE_WATERS = 4,
    /* Rotation of weighted vertices about an axis through a pivot: angle = weight * t *
     * angle_per_unit. Weights come from a vertex group or a cosine falloff about origin. */
    FM_MUSCLE_ROTATION = 5,
    /* A blend shape: each listed vertex moves by its offset times t, P' = P + t * offset,
     * wherever the vertex is (in sequential mode too). shape_count, shape_vertices,
     * shape_offsets; weight_group (its weight scales the offset), side and the box restrict
     * it as they do the other kinds, tested at rest; without a box of the caller's its box is
     * its vertices' extent. No vertices (shape_count 0) is allowed and moves nothing. */
    FM_MUSCLE_SHAPE = 6
} fm_muscle_kind;

typedef enum fm_side {
    FM_SIDE_BOTH = 0, /* no restriction */
    FM_SIDE_LEFT = 1, /* only vertices with rest x >= side_plane_x (the subject's left) */
    FM_SIDE_RIGHT = 2 /* only vertices with rest x <= side_plane_x */
} fm_side;

#define FM_MUSCLE_HAS_BOX 1u /* box_min/box_max are given; else the box of the influence */

typedef struct fm_muscle_desc {
    uint32_t struct_size;     /* sizeof(fm_muscle_desc) */
    int32_t kind;             /* fm_muscle_kind */
    const char *name;         /* unique within the layer; copied */
    uint32_t flags;           /* FM_MUSCLE_HAS_BOX */
    float origin[3];          /* Po: point of force application (Waters: head; rotation: falloff
                                  centre) */
    float target[3];          /* Pd: point of attraction (Waters: tail) */
    float radius;             /* R, > 0: linear, pinch, sphincter, rotation falloff */
    float gain[3];            /* K per axis: sphincter */
    float gain_axes[9];       /* sphincter: three rows, the unit directions along which gain[0],
                                  gain[1], gain[2] act; orthonormal within 1e-4 (else
                                  FM_ERR_RANGE). Default the identity rows: world x, y, z */
    float fall_start;         /* Waters: fall-off start distance from the tail, >= 0 */
    float fall_end;           /* Waters: fall-off end, > fall_start */
    float zone_degrees;       /* Waters: half angle of the zone of influence, in (0, 90) */
    float pivot[3];           /* rotation: a point on the axis */
    float axis[3];            /* rotation: axis direction (normalised when built) */
    float angle_per_unit;     /* rotation: radians at activation 1 and weight 1 */
    const char *weight_group; /* rotation: vertex group giving per-vertex weights (NULL: the
                                  falloff); other kinds: a mask, only the group's vertices move,
                                  their displacement scaled by their weight (NULL: all) */
    float box_min[3];         /* with FM_MUSCLE_HAS_BOX: only vertices whose rest position is */
    float box_max[3];         /*   inside [box_min, box_max] (inclusive) may move */
    float min_activation;     /* activations are clamped to [min, max]; default [0, 1] */
    float max_activation;
    int32_t side;       /* fm_side */
    float side_plane_x; /* the plane x = side_plane_x splits left from right */
    /* FM_MUSCLE_SHAPE: the vertices it moves (distinct, each below the mesh's vertex count)
     * and their offsets at activation 1, x, y, z each (finite); copied. Other kinds: 0 and
     * NULL, else FM_ERR_INVALID_ARG (not ignored: a reused descriptor is a mistake).
     * The getter (fm_muscles_get_muscle) points them into the layer, as given. */
    uint32_t shape_count;
    const uint32_t *shape_vertices;
    const float *shape_offsets;
} fm_muscle_desc;

/* Fills *desc with defaults for the kind: struct_size set, activation range [0, 1], radius 1,
 * gain (1, 1, 1), gain_axes the identity rows, axis (1, 0, 0), fall_end 1, zone_degrees 45,
 * everything else zero/NULL.
 * kind is an fm_muscle_kind, taken as int32_t like every enum the API takes.
 * Thread-safe. */
FM_API void fm_muscle_desc_default(fm_muscle_desc *desc, int32_t kind);

typedef enum fm_combine_mode {
    FM_COMBINE_NONE = 0,
    /* Each muscle's displacement is computed from the rest pose and the displacements are summed,
     * in an order fixed by the muscles' names: results are bit-identical for any definition
     * order. Displacement muscles are then exactly sparse blend shapes. */
    FM_COMBINE_ADDITIVE = 1,
    /* Muscles apply one after another in definition order, each to the previous one's output,
     * as geoface does. */
    FM_COMBINE_SEQUENTIAL = 2
} fm_combine_mode;

typedef struct fm_muscles_desc {
    uint32_t struct_size; /* sizeof(fm_muscles_desc) */
    int32_t mode;         /* fm_combine_mode; default FM_COMBINE_ADDITIVE */
    const fm_muscle_desc *muscles;
    uint32_t muscle_count;
    const fm_allocator *allocator; /* optional; copied */
} fm_muscles_desc;

FM_API void fm_muscles_desc_default(fm_muscles_desc *desc);

/* Builds a muscle layer over `mesh`, which it references (no copy): the mesh must outlive the
 * layer. Precomputes, for every muscle, the vertices it can move and their rest weights, so a
 * frame touches only those: in additive mode the vertices inside its box, on its side and
 * within its reach at rest; in sequential mode also those that the muscles before it can push
 * into its box (the reach widened by a bound on their movement at the ends of their activation
 * ranges), so this set is larger there. desc NULL (or no muscles) gives a layer of no muscles,
 * whose frames are the rest pose.
 * Returns FM_OK, or FM_ERR_INVALID_ARG (NULL, struct_size, bad kind, mode, side or flags,
 * missing or empty name), FM_ERR_TOO_LARGE (over 4096 muscles, or a layer over SIZE_MAX bytes),
 * FM_ERR_NOT_FINITE, FM_ERR_RANGE (radius <= 0, fall_end <= fall_start, zone
 * outside (0, 90), zero axis, a sphincter's gain_axes not orthonormal, min_activation >
 * max_activation, box_min > box_max, a Waters
 * muscle too short to divide by, a rotation angle or a displacement that overflows a float),
 * FM_ERR_INDEX_RANGE (a shape vertex past the mesh, or listed twice), FM_ERR_NOT_FOUND
 * (weight_group), FM_ERR_DUPLICATE_NAME, FM_ERR_OUT_OF_MEMORY.
 * The message names the muscle ("muscles[3] 'jaw': radius must be > 0 (got -1)").
 * On failure *out is NULL. Thread-safe. Allocates: the layer. */
FM_API fm_result fm_muscles_create(const fm_mesh *mesh, const fm_muscles_desc *desc,
                                   fm_muscles **out, fm_error *err);

FM_API void fm_muscles_destroy(fm_muscles *muscles);

/* What a muscle layer holds. */
typedef struct fm_muscles_info {
    uint32_t struct_size; /* set by the caller: sizeof(fm_muscles_info) */
    uint32_t muscle_count;
    int32_t mode;         /* fm_combine_mode */
    uint32_t reserved;    /* 0 */
    const fm_mesh *mesh;  /* the mesh it is built over */
    uint64_t pair_count;  /* (muscle, vertex) pairs a frame with every muscle active touches */
    /* The evaluation kernels chosen when the layer was built: "avx512", "avx2", "neon" or
     * "scalar" (the reference). The best the CPU runs is chosen, unless the library was built
     * with FM_FORCE_SCALAR or the environment variable FM_KERNEL was "scalar" then. Every
     * kernel matches the scalar one within the tolerance docs/manual.md states. */
    const char *kernel;
} fm_muscles_info;

/* Fills *info (set info->struct_size first). A query: FM_OK or FM_ERR_INVALID_ARG. */
FM_API fm_result fm_muscles_get_info(const fm_muscles *muscles, fm_muscles_info *info);

/* Muscle `muscle` as built: the descriptor it was built from, with its box filled in and
 * FM_MUSCLE_HAS_BOX set, a rotation's axis normalised, and name pointing at the layer's copy
 * (weight_group likewise). Set out->struct_size first (fm_muscle_desc_default does).
 * *out_influence (may be NULL) receives how many vertices it can move.
 * fm_muscles_find gives the index of a name. Queries: FM_OK, FM_ERR_INVALID_ARG,
 * FM_ERR_INDEX_RANGE or FM_ERR_NOT_FOUND. */
FM_API fm_result fm_muscles_get_muscle(const fm_muscles *muscles, uint32_t muscle,
                                       fm_muscle_desc *out, uint32_t *out_influence);
FM_API fm_result fm_muscles_find(const fm_muscles *muscles, const char *name, uint32_t *out_index);

/* Evaluates one frame: positions of every vertex for the given activations.
 *
 * activations: activation_count values (the muscle_count of fm_muscles_get_info), in
 *   definition order; each is clamped to its muscle's range. activations may be NULL only when
 *   the count is 0.
 * out, stride: out receives x, y, z floats of vertex i at (char *)out + i * stride.
 * Returns FM_OK, or FM_ERR_INVALID_ARG (NULL pointer, wrong count), FM_ERR_BAD_STRIDE,
 * FM_ERR_MISALIGNED or FM_ERR_NOT_FINITE (a NaN or infinite activation), with nothing written.
 * Thread-safe: any number of threads may evaluate one layer at once with their own buffers.
 * Allocates: never. */
FM_API fm_result fm_muscles_evaluate(const fm_muscles *muscles, const float *activations,
                                     uint32_t activation_count, float *out, uint32_t stride);

/* The same for the vertices [begin, end) only, so a job system can split one face over
 * threads. out still points at vertex 0's slot; only the slots of [begin, end) are written.
 * Evaluating disjoint ranges that cover the mesh gives exactly fm_muscles_evaluate's result.
 * Errors as above, plus FM_ERR_INDEX_RANGE (begin > end or end > vertex count). */
FM_API fm_result fm_muscles_evaluate_range(const fm_muscles *muscles, const float *activations,
                                           uint32_t activation_count, uint32_t begin, uint32_t end,
                                           float *out, uint32_t stride);

#ifdef FM_EXPERIMENTAL
/* ---------------------------------------------------------------------------------------------
 * Experimental: Waters' geoface data (Parke & Waters 1994), for reproducing that peer on its
 * own files. Its shape may change in any minor release (rig files will cover part of it). */

typedef struct fm_waters_desc {
    uint32_t struct_size;          /* sizeof(fm_waters_desc) */
    int32_t mode;                  /* fm_combine_mode of the muscles; default SEQUENTIAL, as
                                      geoface evaluates them */
    const fm_allocator *allocator; /* optional; copied */
} fm_waters_desc;

/* Fills *desc with defaults (struct_size set, FM_COMBINE_SEQUENTIAL, no allocator). */
FM_API void fm_waters_desc_default(fm_waters_desc *desc);

/* Loads the geoface face: faceline.dat (count, then x y z per line: a half face, x <= 0) and
 * index.dat (count, then 4 one-based indices per line; a first index of 1000 marks the
 * triangle of the other three, otherwise the quad splits into (1 2 3) and (1 3 4)).
 * The half is mirrored as geoface does: each triangle is followed by its image under x -> -x
 * with its first two corners swapped; vertices are welded by exact position (-0 and +0 are one
 * position) and numbered in order of first use; half-face vertices no triangle uses are dropped.
 * desc may be NULL (only its allocator is used).
 * Returns FM_OK, FM_ERR_INVALID_ARG, FM_ERR_IO, FM_ERR_PARSE ("path:line:column: expected ...,
 * found ..."), FM_ERR_INDEX_RANGE (an index of 0 or past the count), FM_ERR_DEGENERATE (with
 * its index.dat line), FM_ERR_NO_VERTICES (a count of 0), FM_ERR_NOT_FINITE, FM_ERR_TOO_LARGE,
 * FM_ERR_OUT_OF_MEMORY. On failure *out_mesh is NULL. Thread-safe. */
FM_API fm_result fm_waters_load_face(const char *faceline_path, const char *index_path,
                                     const fm_waters_desc *desc, fm_mesh **out_mesh,
                                     fm_error *err);

/* Loads muscle.dat (count, then per muscle: name; head x y z; tail x y z; fall_start fall_end
 * zone clamp) and builds FM_MUSCLE_WATERS muscles over `mesh`, in the file's order, with the
 * activation range [-10, 10] (geoface itself sets none; its data uses 0 to 3.9), combined by
 * desc->mode (FM_COMBINE_SEQUENTIAL, the default, reproduces geoface).
 * Returns as fm_waters_load_face, plus the errors of fm_muscles_create, whose message then
 * carries the line of the muscle's name. Thread-safe. */
FM_API fm_result fm_waters_load_muscles(const fm_mesh *mesh, const char *path,
                                        const fm_waters_desc *desc, fm_muscles **out,
                                        fm_error *err);

/* Activation tables: named rows of one activation per muscle (geoface's expression macros). */
typedef struct fm_activation_table fm_activation_table;

/* Loads expression-macros.dat: count, then per row a name line and `Name value` pairs, as many
 * values as `width` (the muscle count; names are matched by order, not spelling). desc may be
 * NULL (only its allocator is used).
 * Returns FM_OK, FM_ERR_INVALID_ARG (width 0), FM_ERR_IO, FM_ERR_PARSE, FM_ERR_NOT_FINITE,
 * FM_ERR_DUPLICATE_NAME (two rows of one name), FM_ERR_TOO_LARGE, FM_ERR_OUT_OF_MEMORY, with
 * path:line:column in the message. On failure *out is NULL. Thread-safe. */
FM_API fm_result fm_waters_load_expressions(const char *path, uint32_t width,
                                            const fm_waters_desc *desc, fm_activation_table **out,
                                            fm_error *err);

FM_API void fm_activation_table_destroy(fm_activation_table *table);

typedef struct fm_activation_table_info {
    uint32_t struct_size; /* set by the caller: sizeof(fm_activation_table_info) */
    uint32_t row_count;
    uint32_t width; /* values per row */
} fm_activation_table_info;

/* The table's size, and row `row`'s name and `width` values (pointing into the table).
 * fm_activation_table_find gives the row of a name. Queries: FM_OK, FM_ERR_INVALID_ARG,
 * FM_ERR_INDEX_RANGE or FM_ERR_NOT_FOUND. */
FM_API fm_result fm_activation_table_get_info(const fm_activation_table *table,
                                              fm_activation_table_info *info);
FM_API fm_result fm_activation_table_get_row(const fm_activation_table *table, uint32_t row,
                                             const char **out_name, const float **out_values);
FM_API fm_result fm_activation_table_find(const fm_activation_table *table, const char *name,
                                          uint32_t *out_row);
#endif /* FM_EXPERIMENTAL */

/* ---------------------------------------------------------------------------------------------
 * The built-in face: a procedural, symmetric human face generated by the library, no data files.
 *
 * Units are metres, +Y up, +Z toward the viewer, the subject's left at +X; the eye line is at
 * y = 0 and the face is symmetric about x = 0. Polygons are quads (triangles at the poles),
 * counter-clockwise seen from outside (the mouth cavity's seen from inside it), with per-corner
 * UVs: the skin grid spans [0, 0.8] x [0, 1] (u across, v up), each eye a disc to its right
 * (the eyeball's front half; its back half on the disc's rim), the teeth, tongue, cavity and
 * eye sockets strips within [0.82, 0.98] x [0, 0.46], and the back of the head the UVs of the
 * skin's edge it continues. The skin is one sheet; the mouth and eyes are slits in it (the
 * upper and lower lip and lid rows are separate vertices, not bridged). After the skin's
 * vertices come, in this order: the eyeballs (spheres of radius 10.5 mm, the front pole the
 * pupil), the upper and lower teeth (closed bands along a dental arch), the tongue (a closed
 * mound on the floor of the mouth), the mouth cavity (a pouch open toward the lips) and the
 * back of the head (skull and neck, closing the skin behind, then a socket ring behind each
 * eye).
 *
 * Vertex groups: skin (the face's sheet, the first vertices), lips_upper, lips_lower, jaw
 * (weights: how much each skin vertex follows the jaw), maxilla (the upper face: 1 - jaw on the
 * skin), chin, eyelid_upper_l/_r (weights for the lid rotation: on the margin they make one
 * rotation lay it exactly onto the lower margin, see docs/manual.md 9.1), eyelid_lower_l/_r,
 * brow_l/_r, cheek_l/_r, nose, forehead, skin_but_lid_margins (the skin, 0 on both lid margins
 * and the eye corners: the mask of the brow and eye-ring muscles); eyeball_l/_r, teeth_upper,
 * teeth_lower, tongue, mouth_cavity, head_back (the back of the head and the sockets),
 * eye_socket_l/_r (weight 1 each); jaw_bone (the jaw rotation's weights: jaw on the skin, 1 on
 * the lower teeth and the tongue, on the cavity 1 below fading to 0 above the mouth line, under
 * the chin fading to 0 over the first rings of the back of the head).
 * Landmarks: mouth_corner_l/_r, lip_upper_mid, lip_lower_mid, nose_tip, chin, eye_inner_l/_r,
 * eye_outer_l/_r, eye_centre_l/_r (the eyeball's front pole; its centre lies 10.5 mm straight
 * behind), eyelid_upper_mid_l/_r, eyelid_lower_mid_l/_r, brow_inner_l/_r, brow_outer_l/_r,
 * forehead, nose_bridge, teeth_upper_mid, teeth_lower_mid (the middle of each row's biting
 * edge), tongue_tip. */

typedef struct fm_builtin_face_desc {
    uint32_t struct_size;          /* sizeof(fm_builtin_face_desc) */
    uint32_t detail;               /* 1, 2 or 3 (1570, 2682, 3854 vertices); 0: 2 */
    const fm_allocator *allocator; /* optional; copied */
} fm_builtin_face_desc;

/* Fills *desc with defaults (struct_size set, detail 0, no allocator). Thread-safe. */
FM_API void fm_builtin_face_desc_default(fm_builtin_face_desc *desc);

/* Generates the built-in face. The same detail always gives the same mesh, bit for bit.
 * Returns FM_OK, FM_ERR_INVALID_ARG (NULL, struct_size, detail above 3) or
 * FM_ERR_OUT_OF_MEMORY; on failure *out is NULL. Thread-safe. Allocates: the mesh. */
FM_API fm_result fm_builtin_face_create(const fm_builtin_face_desc *desc, fm_mesh **out,
                                        fm_error *err);

/* ---------------------------------------------------------------------------------------------
 * Rigs: a muscle layer with its action units (FACS numbering where one fits), immutable once
 * built, so that any number of faces on any number of threads can share one. */

typedef struct fm_rig fm_rig;

/* An action unit: a named, weighted set of muscle channels. At AU value v, each of its muscles
 * receives v * weight (added to whatever else drives that muscle). */
typedef struct fm_action_unit_desc {
    uint32_t struct_size;       /* sizeof(fm_action_unit_desc) */
    uint32_t number;            /* FACS number, 0 for none */
    const char *name;           /* unique within the rig, e.g. "AU12L"; copied */
    const char *description;    /* optional, e.g. "lip corner puller"; copied */
    int32_t side;               /* fm_side: FM_SIDE_LEFT for the subject's left form */
    uint32_t channel_count;     /* >= 1 */
    const char *const *muscles; /* channel_count muscle names of the rig's layer */
    const float *weights;       /* channel_count finite weights */
} fm_action_unit_desc;

/* Fills *desc with an empty descriptor (struct_size set, side FM_SIDE_BOTH). Thread-safe. */
FM_API void fm_action_unit_desc_default(fm_action_unit_desc *desc);

typedef struct fm_rig_desc {
    uint32_t struct_size;      /* sizeof(fm_rig_desc) */
    const fm_muscles *muscles; /* referenced, not copied: must outlive the rig */
    const fm_action_unit_desc *action_units;
    uint32_t action_unit_count;
    const fm_allocator *allocator; /* optional; copied */
} fm_rig_desc;

/* Fills *desc with an empty descriptor (struct_size set). Thread-safe. */
FM_API void fm_rig_desc_default(fm_rig_desc *desc);

/* Builds a rig over a caller's muscle layer (desc->muscles; a NULL desc has none:
 * FM_ERR_INVALID_ARG).
 * Returns FM_OK, FM_ERR_INVALID_ARG (NULL, struct_size, empty name, no channels, bad side),
 * FM_ERR_NOT_FOUND (a muscle name), FM_ERR_DUPLICATE_NAME (two action units of one name, or one
 * muscle twice in an action unit), FM_ERR_NOT_FINITE (a weight), FM_ERR_RANGE (a weight beyond
 * +-1000), FM_ERR_TOO_LARGE (over 4096 action units or channels) or FM_ERR_OUT_OF_MEMORY; the
 * message names the action unit. On failure *out is NULL.
 * Thread-safe. Allocates: the rig. */
FM_API fm_result fm_rig_create(const fm_rig_desc *desc, fm_rig **out, fm_error *err);

typedef struct fm_default_rig_desc {
    uint32_t struct_size;          /* sizeof(fm_default_rig_desc) */
    uint32_t detail;               /* of the built-in face (see fm_builtin_face_desc) */
    int32_t mode;                  /* fm_combine_mode; default FM_COMBINE_ADDITIVE */
    const fm_allocator *allocator; /* optional; copied */
} fm_default_rig_desc;

/* Fills *desc with defaults (struct_size set, detail 0, additive). Thread-safe. */
FM_API void fm_default_rig_desc_default(fm_default_rig_desc *desc);

/* Builds the default rig: the built-in face, its muscles placed from the face's landmarks
 * (fm_rig_create_from_landmarks on the built-in face; docs/manual.md has the list) and the FACS action units AU1 ... AU46 with their left and right
 * forms (AU12L, AU12R) where FACS has them. The rig owns its mesh and muscle layer.
 * desc may be NULL for defaults.
 * Returns FM_OK, FM_ERR_INVALID_ARG or FM_ERR_OUT_OF_MEMORY; on failure *out is NULL.
 * Thread-safe. Allocates: the rig, its mesh and layer. */
FM_API fm_result fm_rig_create_default(const fm_default_rig_desc *desc, fm_rig **out,
                                       fm_error *err);

enum {
    FM_LANDMARK_RIG_STRICT = 1u << 0 /* a warning of the report (below) fails the call */
};

typedef struct fm_landmark_rig_desc {
    uint32_t struct_size;              /* sizeof(fm_landmark_rig_desc) */
    int32_t mode;                      /* fm_combine_mode; default FM_COMBINE_ADDITIVE */
    const fm_landmark_desc *landmarks; /* add to or replace the mesh's own, by name */
    uint32_t landmark_count;
    uint32_t flags;                /* FM_LANDMARK_RIG_* */
    const char *landmarks_path;    /* optional landmarks file, read before `landmarks` */
    const fm_allocator *allocator; /* optional; copied */
} fm_landmark_rig_desc;

/* Fills *desc with defaults (struct_size set, additive, no landmarks). Thread-safe. */
FM_API void fm_landmark_rig_desc_default(fm_landmark_rig_desc *desc);

/* Rigs any face mesh from its landmarks: the default rig's muscles and its 56 action units,
 * placed in the face's own frame (found from the landmarks: any position, orientation and unit;
 * left and right from the names), with the vertex groups the muscles need (lips, jaw, maxilla,
 * lid margins, the skin and its left and right halves) inferred from the landmarks and the
 * surface, so the built-in expressions and the default visemes play on it. A group the mesh has
 * already is used as it is. The rig owns a copy of the mesh with the inferred groups added
 * (vertex ids unchanged; fm_rig_get_info gives it); `mesh` may be destroyed afterwards. The
 * default rig is this function applied to the built-in face. fm_rig_get_report tells what was
 * given, inferred and found.
 * Returns FM_OK, or FM_ERR_INVALID_ARG (NULL, struct_size, mode, flags), FM_ERR_NOT_FOUND (a
 * required landmark), FM_ERR_INDEX_RANGE (a landmark's vertex), FM_ERR_IO / FM_ERR_PARSE (the
 * landmarks file), FM_ERR_RANGE (landmarks that cannot be a face: coincident, or mirrored, with
 * the nose pointing into the head; with FM_LANDMARK_RIG_STRICT also any warning) or
 * FM_ERR_OUT_OF_MEMORY; the message says which landmark. On failure *out is NULL.
 * Thread-safe. Allocates: the rig, its mesh and layer. */
FM_API fm_result fm_rig_create_from_landmarks(const fm_mesh *mesh,
                                              const fm_landmark_rig_desc *desc, fm_rig **out,
                                              fm_error *err);

FM_API void fm_rig_destroy(fm_rig *rig);

/* What a rig holds. */
typedef struct fm_rig_info {
    uint32_t struct_size; /* set by the caller: sizeof(fm_rig_info) */
    uint32_t action_unit_count;
    uint32_t muscle_count;
    uint32_t vertex_count;
    const fm_mesh *mesh;
    const fm_muscles *muscles;
} fm_rig_info;

/* Fills *info (set info->struct_size first). A query: FM_OK or FM_ERR_INVALID_ARG. */
FM_API fm_result fm_rig_get_info(const fm_rig *rig, fm_rig_info *info);

/* What fm_rig_create_from_landmarks (or fm_rig_create_default) found: the face frame, the
 * landmarks given and inferred, the groups inferred, how well the lids close, and warnings (a
 * muscle that moves no vertex, lids it cannot close). For a rig from fm_rig_create every
 * number is 0 and text is "". */
typedef struct fm_rig_report {
    uint32_t struct_size;          /* set by the caller: sizeof(fm_rig_report) */
    uint32_t warning_count;        /* lines of text that start with "warning: " */
    uint32_t landmarks_inferred;   /* landmarks the rig placed itself */
    uint32_t groups_inferred;      /* vertex groups it added to the mesh */
    float origin[3];               /* the face frame: between the eye centres, */
    float left[3];                 /* towards the subject's left, */
    float up[3];                   /* up the face, */
    float forward[3];              /* out of the face (left x up), unit vectors */
    float scale;                   /* the distance between the eye centres, in mesh units */
    float lid_closed_gap[2];       /* left, right: the lid gap at AU45 1 over the rest gap (0:
                                      closed; -1: the mesh has no lid geometry) */
    float lip_rest_gap;            /* the gap between the lip mids at rest, over scale */
    const char *text;              /* the whole report, one finding a line; valid while the rig
                                      lives */
} fm_rig_report;

/* Fills *report (set report->struct_size first). A query: FM_OK or FM_ERR_INVALID_ARG. */
FM_API fm_result fm_rig_get_report(const fm_rig *rig, fm_rig_report *report);

/* By name ("AU12L"): FM_OK and the index, FM_ERR_NOT_FOUND or FM_ERR_INVALID_ARG. */
FM_API fm_result fm_rig_find_action_unit(const fm_rig *rig, const char *name, uint32_t *out_index);
/* By FACS number and side (fm_side; FM_SIDE_BOTH for the bilateral form): FM_OK and the
 * index, FM_ERR_NOT_FOUND, or FM_ERR_INVALID_ARG (NULL, number 0, a bad side). */
FM_API fm_result fm_rig_find_action_unit_number(const fm_rig *rig, uint32_t number, int32_t side,
                                                uint32_t *out_index);
/* The action unit as built: its strings and arrays point into the rig (valid until destroyed).
 * Set out->struct_size first (fm_action_unit_desc_default does). A query. */
FM_API fm_result fm_rig_get_action_unit(const fm_rig *rig, uint32_t index,
                                        fm_action_unit_desc *out);

/* ---------------------------------------------------------------------------------------------
 * ARKit's 52 face blend shapes (docs/manual.md, "ARKit"): Apple's names in Apple's order, each
 * defined as a combination of FACS action units, so that weights captured for ARKit drive any
 * rig (fm_face_set_arkit) and a rig bakes to morph targets an ARKit pipeline reads (glTF). A
 * term whose action unit a rig lacks is skipped on that rig, so a shape the rig cannot make
 * moves nothing there (docs/manual.md lists them for the default rig: no gaze, no tongue). */

#define FM_ARKIT_SHAPE_COUNT 52u

typedef struct fm_arkit_term {
    const char *action_unit; /* a name fm_rig_find_action_unit takes ("AU12L") */
    float value;             /* the unit's value at shape weight 1 */
} fm_arkit_term;

typedef struct fm_arkit_shape {
    uint32_t struct_size;       /* set by the caller: sizeof(fm_arkit_shape) */
    uint32_t term_count;        /* its action units, as FACS describes the shape */
    const char *name;           /* Apple's spelling: "eyeBlinkLeft" */
    const fm_arkit_term *terms; /* static data, term_count of them */
} fm_arkit_shape;

/* Shape `index`, 0 to 51 in Apple's order (eyeBlinkLeft first, tongueOut last). A query:
 * FM_OK, FM_ERR_INVALID_ARG or FM_ERR_INDEX_RANGE. */
FM_API fm_result fm_arkit_get_shape(uint32_t index, fm_arkit_shape *out);
/* By name, Apple's ("eyeBlinkLeft") or with its first letter capitalised, as Live Link Face
 * writes it ("EyeBlinkLeft"): FM_OK and the index, FM_ERR_NOT_FOUND or FM_ERR_INVALID_ARG. */
FM_API fm_result fm_arkit_find_shape(const char *name, uint32_t *out_index);

/* ---------------------------------------------------------------------------------------------
 * Solving: the values that best reproduce given positions of some vertices (a capture frame, a
 * sculpted pose, the shape of an ARKit blend shape), over a rig's muscles, its action units or
 * ARKit's 52 shapes. docs/manual.md ("Solving") gives the method and its measured fit.
 *
 * The unknowns x are the space's values (FM_SOLVE_*), mapped to muscle activations as a face
 * maps them (a muscle receives the sum of value times weight over the action units that drive
 * it, clamped to its range). The solver minimises
 *
 *     E(x) = sum_i w_i |p_i(x) - t_i|^2 + S (regularization |x|^2 + 2 sparsity sum_c |x_c|)
 *
 * over lower <= x <= upper, where p_i(x) is target vertex i's position (as fm_muscles_evaluate
 * gives it), t_i its target and w_i its weight. S is the rig's own scale of motion: the median,
 * over the unknowns that move a target, of sum_i w_i |dp_i/dx_c|^2 at rest, so that the two
 * factors are unit-free: at regularization 1e-4 a value of 1 costs 1e-4 of what a typical
 * unknown's full motion costs (a unit of much smaller motion than the median shrinks more).
 * Sparsity prefers few values to many small ones (AU12 over AU12L with AU12R). Displacement and
 * shape muscles are linear in their activation in additive mode, so while no rotation turns the
 * first step finds the minimum exactly (a box-constrained quadratic, solved by an active-set
 * method); rotations (jaw, lids) are linearised at the current values and the step repeated
 * (Gauss-Newton, with the step halved when it does not lower E). Unknowns of identical motion
 * (on the default rig AU43, AU45 and AU46 move the same lid) share a value between them. */

typedef struct fm_solver fm_solver;

typedef enum fm_solve_space {
    FM_SOLVE_ACTION_UNITS = 0, /* one value per action unit of the rig, in [0, 1] */
    FM_SOLVE_MUSCLES = 1,      /* one per muscle of the layer, in its activation range */
    FM_SOLVE_ARKIT = 2         /* ARKit's 52 weights in Apple's order, in [0, 1]; a shape the
                                  rig cannot make has no motion and solves to 0 */
} fm_solve_space;

enum {
    /* The targets are in a frame of their own (a tracker's camera, another unit): a similarity
     * (rotation, translation, uniform scale) from the rig's frame to theirs is found with the
     * values, by turns (Horn's closed form for the pose, then a solver step), and reported.
     * Needs 3 or more target vertices; on one line they leave the turn about it unknown. */
    FM_SOLVE_ALIGN = 1u << 0
};

typedef struct fm_solver_desc {
    uint32_t struct_size;     /* sizeof(fm_solver_desc) */
    int32_t space;            /* fm_solve_space; default FM_SOLVE_ACTION_UNITS */
    uint32_t flags;           /* FM_SOLVE_* */
    uint32_t vertex_count;    /* target vertices; 0: every vertex of the rig's mesh, in order */
    float regularization;     /* >= 0; prefers small values (see above); default 1e-4 */
    float sparsity;           /* >= 0; prefers few values (see above); default 1e-4 */
    uint32_t max_iterations;  /* linearisations per solve, at most 1000; 0: 30 */
    float tolerance;          /* in [0, 1): iterations stop once a step lowers E by less than
                                 this share of E; 0: 1e-6 */
    const uint32_t *vertices; /* vertex_count distinct vertex ids, the order of the targets */
    const float *weights;     /* optional: vertex_count weights, finite and >= 0; NULL: all 1 */
    const float *lower;       /* optional: a lower bound per unknown; NULL: the space's */
    const float *upper;       /* optional: an upper bound per unknown; NULL: the space's */
    const fm_allocator *allocator; /* optional; copied */
} fm_solver_desc;

/* Fills *desc with defaults (struct_size set, action units, every vertex, weights 1, the
 * space's bounds, regularization and sparsity 1e-4, max_iterations and tolerance 0 (30 and
 * 1e-6), no allocator). Thread-safe. */
FM_API void fm_solver_desc_default(fm_solver_desc *desc);

/* Builds a solver over `rig` (referenced: it must outlive the solver), with the part of each
 * muscle's motion that does not depend on the values computed once here. desc may be NULL for
 * the defaults.
 * Returns FM_OK, or FM_ERR_INVALID_ARG (NULL, struct_size, space, flags, vertices NULL with a
 * count, a vertex given twice, lower above upper), FM_ERR_INDEX_RANGE (a vertex id),
 * FM_ERR_NOT_FINITE (a weight, bound, factor or the tolerance), FM_ERR_RANGE (a negative weight or factor, no
 * weight above 0, max_iterations above 1000, tolerance outside [0, 1), FM_SOLVE_ALIGN with
 * fewer than 3 vertices),
 * FM_ERR_UNSUPPORTED (a rig in sequential mode: its muscles are not separable), FM_ERR_TOO_LARGE
 * (over 1024 muscles or unknowns) or FM_ERR_OUT_OF_MEMORY; the message names the element. On
 * failure *out is NULL. Thread-safe. Allocates: the solver, with every buffer a solve uses. */
FM_API fm_result fm_solver_create(const fm_rig *rig, const fm_solver_desc *desc, fm_solver **out,
                                  fm_error *err);

FM_API void fm_solver_destroy(fm_solver *solver);

typedef struct fm_solver_info {
    uint32_t struct_size;   /* set by the caller: sizeof(fm_solver_info) */
    int32_t space;          /* fm_solve_space */
    uint32_t unknown_count; /* the values a solve writes: action units, muscles or 52 */
    uint32_t vertex_count;  /* target vertices a solve reads */
    uint32_t flags;
} fm_solver_info;

/* Fills *info (set info->struct_size first). A query: FM_OK or FM_ERR_INVALID_ARG. */
FM_API fm_result fm_solver_get_info(const fm_solver *solver, fm_solver_info *info);

/* What one solve found. Errors are distances in the rig's mesh units (with FM_SOLVE_ALIGN,
 * after the targets are brought into the rig's frame by the inverse of the pose). */
typedef struct fm_solve_report {
    uint32_t struct_size;  /* set by the caller: sizeof(fm_solve_report) */
    uint32_t iterations;   /* linearisations made */
    float rms_error;       /* sqrt(sum w_i |p_i - t_i|^2 / sum w_i) at the solution */
    float max_error;       /* the largest |p_i - t_i| over targets of weight above 0 */
    float rest_rms_error;  /* rms_error of the rest pose (all values 0): what there was to fit */
    float scale;           /* the pose: target = scale * rotation * p + translation; with */
    float rotation[9];     /* FM_SOLVE_ALIGN as found, else 1, the identity and 0. rotation */
    float translation[3];  /* is row-major and proper (determinant +1) */
} fm_solve_report;

/* Solves for one set of targets.
 * targets, stride: vertex_count x, y, z floats (in the order of desc->vertices), target j at
 *   (const char *)targets + j * stride.
 * initial: optional starting values (count of them, clamped to the bounds), e.g. the previous
 *   frame's result when solving a sequence; NULL starts from 0. It may be `out`.
 * out: receives count values (count = fm_solver_info.unknown_count).
 * report: optional (NULL or with struct_size set).
 * Returns FM_OK, or FM_ERR_INVALID_ARG (NULL, wrong count), FM_ERR_BAD_STRIDE,
 * FM_ERR_MISALIGNED or FM_ERR_NOT_FINITE (a target or initial value), with nothing written.
 * A solve works in the solver's own buffers: one thread at a time per solver (create one per
 * thread; they may share the rig). Allocates: never. */
FM_API fm_result fm_solver_solve(fm_solver *solver, const float *targets, uint32_t stride,
                                 const float *initial, float *out, uint32_t count,
                                 fm_solve_report *report);

/* ---------------------------------------------------------------------------------------------
 * Expressions: named, weighted sets of a rig's action units (smile, frown, ...). */

typedef struct fm_expressions fm_expressions;

typedef struct fm_expression_desc {
    uint32_t struct_size;            /* sizeof(fm_expression_desc) */
    uint32_t count;                  /* action units; 0 is allowed (neutral) */
    const char *name;                /* unique within the set; copied */
    const char *const *action_units; /* count action unit names of the rig */
    const float *values;             /* count AU values at intensity 1, each in [0, 1] */
} fm_expression_desc;

/* Fills *desc with an empty descriptor (struct_size set). Thread-safe. */
FM_API void fm_expression_desc_default(fm_expression_desc *desc);

typedef struct fm_expressions_desc {
    uint32_t struct_size; /* sizeof(fm_expressions_desc) */
    /* 1 (the default): the set starts with the built-in expressions: neutral, smile, frown,
     * horror, surprise, kiss, the six basic emotions (happiness, sadness, anger, fear,
     * disgust; surprise is shared) and smirk (one-sided), written in the default rig's action
     * units. 0: the set starts empty. */
    uint32_t builtin;
    const fm_expression_desc *expressions; /* added after the built-in ones; may be NULL */
    uint32_t expression_count;
    const fm_allocator *allocator; /* optional; copied */
} fm_expressions_desc;

/* Fills *desc with defaults (struct_size set, builtin 1, no expressions, no allocator). */
FM_API void fm_expressions_desc_default(fm_expressions_desc *desc);

/* Creates an expression set over `rig`, which it references (the rig must outlive it).
 * desc may be NULL: the built-in set. On a rig without every action unit the built-in set
 * uses, FM_ERR_NOT_FOUND names all of the missing ones (set builtin to 0 there).
 * Returns FM_OK, or the errors of fm_expressions_add (the message naming the expression);
 * on failure *out is NULL. Thread-safe. Allocates: the set. */
FM_API fm_result fm_expressions_create(const fm_rig *rig, const fm_expressions_desc *desc,
                                       fm_expressions **out, fm_error *err);

/* Adds an expression at run time.
 * Returns FM_OK, FM_ERR_INVALID_ARG (NULL, struct_size, empty name), FM_ERR_NOT_FOUND (an action
 * unit), FM_ERR_DUPLICATE_NAME (the name exists, or an action unit is listed twice),
 * FM_ERR_NOT_FINITE, FM_ERR_RANGE (a value outside [0, 1]), FM_ERR_TOO_LARGE or
 * FM_ERR_OUT_OF_MEMORY, with the set unchanged.
 * Thread safety: not while any other call uses this set (a face created over it included):
 * add expressions before sharing the set, or under your own lock. */
FM_API fm_result fm_expressions_add(fm_expressions *expressions, const fm_expression_desc *desc,
                                    fm_error *err);

FM_API void fm_expressions_destroy(fm_expressions *expressions);

typedef struct fm_expressions_info {
    uint32_t struct_size; /* set by the caller: sizeof(fm_expressions_info) */
    uint32_t expression_count;
    const fm_rig *rig;
} fm_expressions_info;

/* Queries (see fm_expressions_add for threads). fm_expressions_get gives the expression as
 * stored: strings and arrays point into the set and stay valid until the next
 * fm_expressions_add or destroy; set out->struct_size first. */
FM_API fm_result fm_expressions_get_info(const fm_expressions *expressions,
                                         fm_expressions_info *info);
FM_API fm_result fm_expressions_find(const fm_expressions *expressions, const char *name,
                                     uint32_t *out_index);
FM_API fm_result fm_expressions_get(const fm_expressions *expressions, uint32_t index,
                                    fm_expression_desc *out);

/* ---------------------------------------------------------------------------------------------
 * Speech, vocabulary: phonemes and visemes (docs/manual.md section 10).
 *
 * The phoneme set is fixed: id 0 is silence ("sil"), ids 1 .. 39 are the 39 ARPAbet phonemes
 * of CMUdict in alphabetical order (AA AE AH AO AW AY B CH D DH EH ER EY F G HH IH IY JH K L M N
 * NG OW OY P R S SH T TH UH UW V W Y Z ZH). The viseme set is fixed too: the 15 mouth shapes
 * sil PP FF TH DD kk CH SS nn RR aa E ih oh ou, ids 0 .. 14 in that order. Every phoneme has
 * one viseme. All functions of this block are thread-safe and never allocate; the four that
 * return a name or id are pure lookups of fixed tables. */

#define FM_PHONEME_COUNT 40u
#define FM_PHONEME_SIL 0u
#define FM_VISEME_COUNT 15u

/* The ARPAbet name ("sil", "AA", ...), the IPA symbol (UTF-8; "" for silence) and the viseme of
 * a phoneme; NULL (or UINT32_MAX) when the id is out of range. */
FM_API const char *fm_phoneme_name(uint32_t phoneme);
FM_API const char *fm_phoneme_ipa(uint32_t phoneme);
FM_API uint32_t fm_phoneme_viseme(uint32_t phoneme);
/* The viseme's name ("sil", "PP", ...); NULL when out of range. */
FM_API const char *fm_viseme_name(uint32_t viseme);

/* Looks a phoneme up by ARPAbet name (any case, with an optional CMUdict stress digit: "AH0",
 * "IY1"), by IPA symbol ("ɑ", "ʃ", "iː"; the manual lists the accepted variants) or as "sil".
 * *out_weight (may be NULL) receives the stress weight: 0.7 for stress 0, 1 for stress 1 or
 * none, 0.85 for stress 2.
 * Returns FM_OK, FM_ERR_INVALID_ARG (NULL) or FM_ERR_NOT_FOUND, with the symbol named in err. */
FM_API fm_result fm_phoneme_find(const char *name, uint32_t *out_phoneme, float *out_weight,
                                 fm_error *err);

/* Maps one of espeak-ng's English phoneme mnemonics, as its phoneme events report them ("aI",
 * "tS", "@L", "_:"), to a phoneme. Pauses ("_" and every name starting with it) are silence.
 * Several mnemonics share one phoneme (manual section 10.1 lists every one, and which are
 * lossy). Note that espeak_EVENT.id.string holds 8 bytes with no NUL when the name fills it:
 * copy it into a 9-byte buffer first.
 * Returns FM_OK, FM_ERR_INVALID_ARG or FM_ERR_NOT_FOUND, with the mnemonic named in err. */
FM_API fm_result fm_phoneme_from_espeak(const char *mnemonic, uint32_t *out_phoneme, fm_error *err);

/* Maps one of Rhubarb Lip Sync's mouth shapes "A" .. "H" or "X" to the phoneme standing for it
 * (A: P, B: S, C: EH, D: AA, E: AO, F: UW, G: F, H: L, X: sil).
 * Returns FM_OK, FM_ERR_INVALID_ARG or FM_ERR_NOT_FOUND, with the shape named in err. */
FM_API fm_result fm_phoneme_from_rhubarb(const char *shape, uint32_t *out_phoneme, fm_error *err);

/* A viseme by name ("PP"; exact case). Returns FM_OK, FM_ERR_INVALID_ARG or FM_ERR_NOT_FOUND. */
FM_API fm_result fm_viseme_find(const char *name, uint32_t *out_viseme, fm_error *err);

/* ---------------------------------------------------------------------------------------------
 * Speech, on a rig: the viseme table (each viseme a set of the rig's action units) and the
 * coarticulation model that blends them, immutable once built. */

typedef struct fm_phonemes fm_phonemes;

typedef struct fm_viseme_desc {
    uint32_t struct_size;            /* sizeof(fm_viseme_desc) */
    uint32_t count;                  /* action units; 0 is allowed (the rest pose) */
    const char *name;                /* one of the 15 viseme names */
    const char *const *action_units; /* count action unit names of the rig */
    const float *values;             /* count values, each in [0, 1] */
} fm_viseme_desc;

/* Fills *desc with an empty descriptor (struct_size set). Thread-safe. */
FM_API void fm_viseme_desc_default(fm_viseme_desc *desc);

typedef struct fm_phonemes_desc {
    uint32_t struct_size;          /* sizeof(fm_phonemes_desc) */
    const fm_viseme_desc *visemes; /* shapes replacing the default ones, by name; may be NULL */
    uint32_t viseme_count;         /* how many; each viseme at most once */
    const fm_allocator *allocator; /* optional; copied */
} fm_phonemes_desc;

/* Fills *desc with defaults (struct_size set, no replaced visemes). Thread-safe. */
FM_API void fm_phonemes_desc_default(fm_phonemes_desc *desc);

/* Builds the viseme table over a rig (desc NULL: every viseme its default shape). Visemes not
 * given in desc take their default shape, written in the default rig's action units (AU10,
 * AU18, AU20, AU22, AU24, AU25, AU26; the manual lists them), so a rig without those units must
 * give all 15.
 * The rig is referenced and must outlive the table.
 * Returns FM_OK, FM_ERR_INVALID_ARG (NULL, struct_size, an unknown viseme name or one given
 * twice), FM_ERR_NOT_FOUND (an action unit the rig lacks), FM_ERR_DUPLICATE_NAME (one unit
 * twice in a viseme), FM_ERR_NOT_FINITE, FM_ERR_RANGE (a value outside [0, 1]),
 * FM_ERR_TOO_LARGE or FM_ERR_OUT_OF_MEMORY, the viseme named in err; on failure *out is NULL.
 * Thread-safe. Allocates: the table. */
FM_API fm_result fm_phonemes_create(const fm_rig *rig, const fm_phonemes_desc *desc,
                                    fm_phonemes **out, fm_error *err);

FM_API void fm_phonemes_destroy(fm_phonemes *phonemes);

typedef struct fm_phonemes_info {
    uint32_t struct_size; /* set by the caller: sizeof(fm_phonemes_info) */
    uint32_t reserved;    /* 0 */
    const fm_rig *rig;
    /* How far ahead of time t a timeline looks, in seconds (0.121): the output at t depends
     * only on phonemes that start before t + lookahead, each pushed with its end (see
     * fm_track_add_phoneme). */
    double lookahead;
} fm_phonemes_info;

/* Queries. fm_phonemes_get_viseme gives a viseme's shape as built: its action units (names
 * point into the rig) and values, the units in the rig's order; set out->struct_size first.
 * fm_phonemes_owns_muscle sets *out_owned to 1 when speech owns the muscle (some viseme drives
 * it: while the face talks, speech replaces the other inputs on it), else 0; a muscle index
 * past the rig's muscles is FM_ERR_INDEX_RANGE. */
FM_API fm_result fm_phonemes_get_info(const fm_phonemes *phonemes, fm_phonemes_info *info);
FM_API fm_result fm_phonemes_get_viseme(const fm_phonemes *phonemes, uint32_t viseme,
                                        fm_viseme_desc *out);
FM_API fm_result fm_phonemes_owns_muscle(const fm_phonemes *phonemes, uint32_t muscle,
                                         int32_t *out_owned);

/* ---------------------------------------------------------------------------------------------
 * Speech, in time: a track of timed phonemes and timed expression keys, evaluated at any time t
 * to smooth action unit values with coarticulation (docs/manual.md section 10.3). Times are in
 * seconds on the caller's clock (that of the audio played beside it). */

typedef struct fm_track fm_track;

typedef struct fm_track_desc {
    uint32_t struct_size;              /* sizeof(fm_track_desc) */
    const fm_expressions *expressions; /* names for expression keys; may be NULL (no keys) */
    uint32_t phoneme_capacity;         /* phonemes held before the track must grow */
    uint32_t key_capacity;             /* expression keys held before the track must grow */
    const fm_allocator *allocator;     /* optional; copied */
} fm_track_desc;

/* Fills *desc with defaults (struct_size set, no expressions, capacities 256 and 16). */
FM_API void fm_track_desc_default(fm_track_desc *desc);

/* Creates an empty track over a viseme table (desc may be NULL for defaults). phonemes (and
 * expressions, which must be over the same rig) are referenced and must outlive the track.
 * Returns FM_OK, FM_ERR_INVALID_ARG, FM_ERR_TOO_LARGE or FM_ERR_OUT_OF_MEMORY; on failure *out
 * is NULL. Thread-safe. Allocates: the track and its reserved capacity. */
FM_API fm_result fm_track_create(const fm_phonemes *phonemes, const fm_track_desc *desc,
                                 fm_track **out, fm_error *err);

FM_API void fm_track_destroy(fm_track *track);

/* Appends a phoneme spoken over [start, end). Phonemes come in time order: start must not be
 * before the end of the previous one (gaps are silence). weight in [0, 2] scales the viseme's
 * values (stress, emphasis; 1 is normal).
 * Times lie within +-1e9 s. The time order holds for the track's whole life: a phoneme may not
 * start before one added earlier ended, even one fm_track_forget_before dropped (only
 * fm_track_clear starts a new time line).
 * This is also the streaming entry: push phonemes as a synthesizer reports them and evaluate
 * at the current time. A phoneme is pushed with its end, so a synthesizer that reports only
 * starts gives each one when the next starts; the output at t is final once every phoneme
 * starting before t + the lookahead (fm_phonemes_get_info) is in, which for such a
 * synthesizer means evaluating one phoneme (or pause) plus the look-ahead behind the newest
 * report.
 * Returns FM_OK, FM_ERR_INVALID_ARG (NULL, phoneme id), FM_ERR_NOT_FINITE, FM_ERR_RANGE (end
 * not after start, a start before the previous end, a time beyond 1e9 s, a bad weight),
 * FM_ERR_TOO_LARGE or FM_ERR_OUT_OF_MEMORY, with the track unchanged.
 * Thread safety: one thread at a time per track, and not while it is evaluated.
 * Allocates: only when the track's capacity is exceeded. */
FM_API fm_result fm_track_add_phoneme(fm_track *track, double start, double end, uint32_t phoneme,
                                      float weight, fm_error *err);

/* Adds a key for an expression of the track's set: its weight (in [0, 1]) at `time`. Between
 * two keys of one expression the weight eases from one to the next (smoothstep); before the
 * first it is the first key's, after the last the last key's. Keys may come in any order; a
 * second key at the same time replaces the first. A key changes the output from the previous
 * key of its expression on, so when streaming, add a key before time reaches that previous key
 * (or accept the change). Errors as fm_track_add_phoneme, and FM_ERR_NOT_FOUND for an
 * expression name (also when the track has no expressions). Thread safety as
 * fm_track_add_phoneme. Allocates: only when the track's key capacity is exceeded. */
FM_API fm_result fm_track_add_expression_key(fm_track *track, double time, const char *expression,
                                             float weight, fm_error *err);

/* Adds a frame of ARKit weights at `time`, as a capture recording gives them: count must be
 * FM_ARKIT_SHAPE_COUNT, the weights in Apple's order, each in [0, 1]. Frames come in increasing
 * time (fm_track_load with FM_TRACK_FORMAT_LIVE_LINK_CSV adds one a row). Between two frames
 * the weights are interpolated linearly; before the first and after the last they are the
 * first's and the last's. fm_face_set_track sets the face's ARKit input from them.
 * Returns FM_OK, FM_ERR_INVALID_ARG (NULL, count), FM_ERR_NOT_FINITE, FM_ERR_RANGE (a time not
 * after the last frame's or beyond 1e9 s, a weight outside [0, 1]), FM_ERR_TOO_LARGE or
 * FM_ERR_OUT_OF_MEMORY, with the track unchanged. Thread safety as fm_track_add_phoneme.
 * Allocates: only when the track's frame capacity is exceeded. */
FM_API fm_result fm_track_add_arkit_frame(fm_track *track, double time, const float *weights,
                                          uint32_t count, fm_error *err);

/* Removes everything (phonemes, keys and frames) and starts a new time line, keeping the capacity.
 * Thread safety as fm_track_add_phoneme. Allocates: never. */
FM_API void fm_track_clear(fm_track *track);

#ifdef FM_EXPERIMENTAL
/* For streaming: drops the phonemes, keys and ARKit frames that can no longer change the
 * output at any time >= `time` (the last key of each expression and the last frame at or
 * before it are kept), so a long-running track stays within its capacity. Returns FM_OK,
 * FM_ERR_INVALID_ARG or FM_ERR_NOT_FINITE. Thread safety as fm_track_add_phoneme.
 * Allocates: never. */
FM_API fm_result fm_track_forget_before(fm_track *track, double time);
#endif /* FM_EXPERIMENTAL */

/* A phoneme on a track: spoken over [start, end) seconds, with its weight. */
typedef struct fm_timed_phoneme {
    double start;
    double end;
    uint32_t phoneme;
    float weight;
} fm_timed_phoneme;

typedef struct fm_track_info {
    uint32_t struct_size; /* set by the caller: sizeof(fm_track_info) */
    uint32_t phoneme_count;
    uint32_t key_count;
    uint32_t arkit_frame_count; /* fm_track_add_arkit_frame */
    const fm_phonemes *phonemes;
    const fm_expressions *expressions; /* NULL when the track has none */
    /* The end of the last phoneme, the time of the last key or that of the last ARKit frame,
     * whichever is latest; 0 when empty. */
    double end_time;
} fm_track_info;

/* Queries; thread-safe while no thread changes the track. fm_track_get_phoneme gives phoneme
 * `index` in time order (a plain record: no struct_size to set). */
FM_API fm_result fm_track_get_info(const fm_track *track, fm_track_info *info);
FM_API fm_result fm_track_get_phoneme(const fm_track *track, uint32_t index,
                                      fm_timed_phoneme *out);

/* The speech at time t: one value per action unit of the rig (count must be
 * the rig's action_unit_count; units no viseme uses get 0) and, in *out_presence (may be NULL),
 * how much speech owns the mouth at t, from 0 (silent) to 1 (talking).
 * Returns FM_OK, FM_ERR_INVALID_ARG (NULL, wrong count) or FM_ERR_NOT_FINITE (t), nothing
 * written. Thread-safe: any number of threads may evaluate one track while no thread changes it.
 * Allocates: never. */
FM_API fm_result fm_track_evaluate(const fm_track *track, double time, float *unit_values,
                                   uint32_t count, float *out_presence);

/* The keyed expression weights at time t: count must be the number of expressions of the
 * track's set (as it is now); the weights of expressions with no key are left as they are.
 * Returns FM_OK, FM_ERR_INVALID_ARG or FM_ERR_NOT_FINITE. Thread safety and allocation as
 * fm_track_evaluate. */
FM_API fm_result fm_track_evaluate_expressions(const fm_track *track, double time, float *weights,
                                               uint32_t count);

/* The ARKit weights at time t (count must be FM_ARKIT_SHAPE_COUNT): FM_OK with them written,
 * FM_ERR_NOT_FOUND when the track has no ARKit frames (nothing written), FM_ERR_INVALID_ARG or
 * FM_ERR_NOT_FINITE. Thread safety and allocation as fm_track_evaluate. */
FM_API fm_result fm_track_evaluate_arkit(const fm_track *track, double time, float *weights,
                                         uint32_t count);

/* Phoneme track files (docs/formats.md), appended to a track as fm_track_add_phoneme would,
 * all or nothing:
 *   FM_TRACK_FORMAT_TSV: lines "start end phoneme [weight]" (seconds; a phoneme as
 *     fm_phoneme_find takes it, so a CMUdict stress digit sets the weight); '#' starts a comment.
 *   FM_TRACK_FORMAT_RHUBARB_TSV: Rhubarb Lip Sync's TSV output, lines "start shape"; each cue
 *     lasts until the next one starts; the last cue must be X (silence) and only ends the one
 *     before it.
 *   FM_TRACK_FORMAT_RHUBARB_JSON: Rhubarb Lip Sync's JSON output ("mouthCues" with start, end
 *     and value; other members are ignored).
 *   FM_TRACK_FORMAT_LIVE_LINK_CSV: a Live Link Face recording: a header row "Timecode,
 *     BlendShapeCount," and column names, then one row a frame, added as ARKit frames. Columns
 *     are found by their header names (ARKit's names, capitalised; any subset; the head and eye
 *     rotations and unknown columns are skipped; shapes without a column are 0); Timecode is
 *     HH:MM:SS:FF.fff, its frame rate the smallest of 24, 25, 30, 50 and 60 that every FF of the
 *     file is below; times are seconds from the first row. */
typedef enum fm_track_format {
    FM_TRACK_FORMAT_NONE = 0,
    FM_TRACK_FORMAT_TSV = 1,
    FM_TRACK_FORMAT_RHUBARB_TSV = 2,
    FM_TRACK_FORMAT_RHUBARB_JSON = 3,
    FM_TRACK_FORMAT_LIVE_LINK_CSV = 4
} fm_track_format;

/* Reads a track file (fm_track_load) or text in memory (fm_track_parse; name is used in
 * messages, NULL means "<memory>") of the given fm_track_format.
 * Returns FM_OK, FM_ERR_INVALID_ARG, FM_ERR_IO, FM_ERR_PARSE (err holds path:line:column and
 * what was expected, e.g. an unknown phoneme named), FM_ERR_RANGE (times out of order),
 * FM_ERR_TOO_LARGE or FM_ERR_OUT_OF_MEMORY, with the track unchanged.
 * Thread safety as fm_track_add_phoneme. Allocates: the file's text, and track growth. */
FM_API fm_result fm_track_load(fm_track *track, const char *path, int32_t format, fm_error *err);
FM_API fm_result fm_track_parse(fm_track *track, const char *text, size_t size, const char *name,
                                int32_t format, fm_error *err);

/* ---------------------------------------------------------------------------------------------
 * Audio: a WAV file read into mono float samples at a chosen rate, so that recorded speech can
 * be listened to (lip sync) and played beside the face; docs/formats.md "WAV audio" has the
 * details. The library only reads the file; recognising its phonemes is left to an optional
 * program (fm-sync), so the core depends on nothing.
 *
 * RIFF/WAVE with a fmt chunk of format 1 (integer PCM: 8-bit unsigned, 16, 24 or 32-bit
 * signed), 3 (IEEE float: 32 or 64-bit) or 0xFFFE (WAVE_FORMAT_EXTENSIBLE with either of those
 * sub-formats); 1 to 8 channels, averaged to one; any sample rate from 1 Hz to 768 kHz,
 * resampled to desc->sample_rate when that differs (a windowed-sinc low-pass, so that speech
 * at 44.1 kHz read at 16 kHz does not alias). Chunks other than fmt and data are skipped; an
 * odd-sized chunk's pad byte is honoured; a data chunk whose size runs past the file (a
 * recording cut short) is an error, unless the size is 0 or 0xFFFFFFFF (a stream written
 * before its length was known), where the data is read to the end of the file. Messages read
 * "path: byte N: ..." with the offset of the field at fault. */

typedef struct fm_audio fm_audio;

typedef enum fm_audio_encoding {
    FM_AUDIO_PCM = 1,  /* integer samples */
    FM_AUDIO_FLOAT = 3 /* IEEE floating point samples */
} fm_audio_encoding;

typedef struct fm_audio_desc {
    uint32_t struct_size;          /* sizeof(fm_audio_desc) */
    uint32_t sample_rate;          /* of the samples given back, 1000 to 192000; 0: the file's */
    uint64_t max_file_bytes;       /* fm_audio_load only; 0: the default limit, 1 GiB */
    const fm_allocator *allocator; /* optional; copied */
} fm_audio_desc;

/* Fills *desc with defaults (struct_size set, the file's rate, the default limit, no
 * allocator). Thread-safe. */
FM_API void fm_audio_desc_default(fm_audio_desc *desc);

/* Reads a WAV file. desc may be NULL for defaults.
 * Returns FM_OK, FM_ERR_INVALID_ARG (NULL, struct_size, a sample_rate outside its range),
 * FM_ERR_IO (as every loader: not a regular file, cannot open, read error), FM_ERR_PARSE (not
 * RIFF/WAVE, no fmt or data chunk, a chunk past the end of the file, a fmt chunk too short,
 * block alignment not channels x bytes per sample), FM_ERR_UNSUPPORTED (a format, sample size
 * or container the library does not read, named: "format 0x0055 (MPEG Layer 3) is not
 * supported", big-endian RIFX, 64-bit RF64), FM_ERR_RANGE (0 or over 8 channels, a sample rate
 * of 0 or above 768 kHz), FM_ERR_NOT_FINITE (a float sample that is NaN or infinite, or a
 * 64-bit one too large for a float), FM_ERR_TOO_LARGE (past max_file_bytes, or over
 * 2^31 samples after resampling) or FM_ERR_OUT_OF_MEMORY. An empty data chunk gives an audio of
 * 0 samples. On failure *out is NULL. Thread-safe. Allocates: the audio, one block. */
FM_API fm_result fm_audio_load(const char *path, const fm_audio_desc *desc, fm_audio **out,
                               fm_error *err);

/* The same from `size` bytes in memory; `name` is used in messages (NULL: "<memory>"). */
FM_API fm_result fm_audio_parse(const void *data, size_t size, const char *name,
                                const fm_audio_desc *desc, fm_audio **out, fm_error *err);

FM_API void fm_audio_destroy(fm_audio *audio);

typedef struct fm_audio_info {
    uint32_t struct_size;      /* set by the caller: sizeof(fm_audio_info) */
    uint32_t sample_rate;      /* of `samples` */
    uint32_t sample_count;     /* mono samples */
    uint32_t source_rate;      /* the file's */
    uint32_t source_channels;  /* the file's, averaged into one */
    uint32_t source_bits;      /* bits per sample in the file: 8, 16, 24, 32 or 64 */
    int32_t source_encoding;   /* fm_audio_encoding */
    uint32_t reserved;         /* 0 */
    double duration;           /* sample_count / sample_rate, seconds */
    const float *samples;      /* sample_count samples in [-1, 1] for PCM (floats as stored),
                                  valid while the audio lives */
} fm_audio_info;

/* Fills *info (set info->struct_size first). A query: FM_OK or FM_ERR_INVALID_ARG. */
FM_API fm_result fm_audio_get_info(const fm_audio *audio, fm_audio_info *info);

/* ---------------------------------------------------------------------------------------------
 * Rig files: a rig with its expressions and visemes in versioned, human-readable JSON
 * (docs/formats.md): the mesh (inline, or the path of an OBJ file beside the rig file), vertex
 * groups, landmarks, every muscle with every parameter, action units, expressions and visemes.
 * Saving then loading gives the same frames bit for bit. */

/* max_file_bytes (reading): the largest file fm_rig_load reads, for the rig file and the OBJ
 * file it names (fm_rig_parse: that OBJ file); 0 means the default, 256 MiB. A larger file
 * fails with FM_ERR_TOO_LARGE before it is read; a path that is not a regular file (a
 * directory, FIFO, socket or device) fails with FM_ERR_IO. */
typedef struct fm_rig_file_desc {
    uint32_t struct_size;          /* sizeof(fm_rig_file_desc) */
    uint32_t flags;                /* 0 */
    const char *mesh_path;         /* writing: refer to this OBJ file (relative to the rig file)
                                      instead of writing the mesh inline; NULL: inline */
    const fm_allocator *allocator; /* reading: optional; copied */
    uint64_t max_file_bytes;       /* reading: 0: the default limit, 256 MiB */
} fm_rig_file_desc;

/* Fills *desc with defaults (struct_size set, mesh inline). Thread-safe. */
FM_API void fm_rig_file_desc_default(fm_rig_file_desc *desc);

/* Writes the rig, and the expressions and visemes over it when not NULL, as a rig file. Returns
 * FM_OK, FM_ERR_INVALID_ARG (NULL rig, expressions or visemes over another rig) or FM_ERR_IO.
 * Thread-safe. Allocates: scratch only. */
FM_API fm_result fm_rig_write(const fm_rig *rig, const fm_expressions *expressions,
                              const fm_phonemes *phonemes, const fm_rig_file_desc *desc,
                              fm_write_fn write, void *user, fm_error *err);
/* The same into a file at `path`, all or nothing, by fm_obj_save's rules: a synced temporary
 * file beside the target renamed over it, symbolic links followed, the old file's mode kept,
 * FM_ERR_IO with any earlier file as it was when anything fails. */
FM_API fm_result fm_rig_save(const fm_rig *rig, const fm_expressions *expressions,
                             const fm_phonemes *phonemes, const fm_rig_file_desc *desc,
                             const char *path, fm_error *err);

/* Reads a rig file: the rig (owning its mesh and muscle layer) and, where the out pointers are
 * not NULL, its expressions (the file's; the built-in ones when it has none) and its visemes
 * (the default visemes when it has none), to be destroyed before the rig. An unknown member is
 * an error unless its name starts with "x-"; a file of a newer format version is refused, saying
 * so. Errors carry "path:line:column: " and the member at fault.
 * Returns FM_OK, FM_ERR_INVALID_ARG, FM_ERR_IO, FM_ERR_PARSE, any error of the create
 * functions the file's parts go through (at the part's line) or FM_ERR_OUT_OF_MEMORY; on
 * failure every out pointer is NULL. Thread-safe. */
FM_API fm_result fm_rig_load(const char *path, const fm_rig_file_desc *desc, fm_rig **out_rig,
                             fm_expressions **out_expressions, fm_phonemes **out_phonemes,
                             fm_error *err);
/* The same from memory: `size` bytes of text; `name` is used in messages (NULL: "<memory>"), and
 * a mesh path in the file is read relative to the current directory. */
FM_API fm_result fm_rig_parse(const char *text, size_t size, const char *name,
                              const fm_rig_file_desc *desc, fm_rig **out_rig,
                              fm_expressions **out_expressions, fm_phonemes **out_phonemes,
                              fm_error *err);

/* ---------------------------------------------------------------------------------------------
 * glTF 2.0 (docs/formats.md, "glTF"): a rig baked into a file engines read (three.js, Blender,
 * Unity, Unreal, Godot), and meshes with morph targets read back in as shape muscles. */

/* Which morph targets a baked file has, in this order (flags, any combination). */
typedef enum fm_gltf_targets {
    FM_GLTF_TARGETS_ACTION_UNITS = 1, /* one per action unit of the rig, named as it ("AU12L") */
    FM_GLTF_TARGETS_VISEMES = 2,      /* one per viseme of desc->phonemes (fm_viseme_name) */
    FM_GLTF_TARGETS_EXPRESSIONS = 4,  /* one per expression of desc->expressions */
    FM_GLTF_TARGETS_ARKIT = 8,        /* ARKit's 52, Apple's names and order; a shape the rig
                                         cannot make is a target that moves nothing */
    FM_GLTF_TARGETS_MUSCLES = 16      /* one per displacement muscle at activation 1: weights
                                         equal to activations give the rig's frame exactly
                                         (FM_GLTF_FORM_MORPHS: also one per rotation muscle) */
} fm_gltf_targets;

/* How rotations are baked. Blend shapes are linear and a rotation is not, so a rotation baked
 * as a morph target is exact only at weight 0 and 1 (docs/formats.md gives the measured error
 * of each form). */
typedef enum fm_gltf_form {
    FM_GLTF_FORM_MORPHS = 0, /* everything as morph targets, each at its value 1 */
    FM_GLTF_FORM_JOINTS = 1  /* rotation muscles (jaw, lids) as joints with skin weights, turned
                                by the animation (8 joints a muscle, each turning by a fraction
                                of its angle); displacement muscles as morph targets */
} fm_gltf_form;

#define FM_GLTF_BINARY 1u     /* write one GLB (fm_gltf_save also chooses it by ".glb") */
#define FM_GLTF_NO_NORMALS 2u /* no normals and no normal deltas */

typedef struct fm_gltf_desc {
    uint32_t struct_size; /* sizeof(fm_gltf_desc) */
    uint32_t targets;     /* fm_gltf_targets flags; 0 means FM_GLTF_TARGETS_ACTION_UNITS */
    int32_t form;         /* fm_gltf_form; default FM_GLTF_FORM_MORPHS */
    uint32_t flags;       /* FM_GLTF_BINARY, FM_GLTF_NO_NORMALS */
    const fm_expressions *expressions; /* over the rig: expression targets, a track's keys */
    const fm_phonemes *phonemes;       /* over the rig: viseme targets */
    /* Optional: an animation ("track") sampling the track's phonemes, expression keys and ARKit
     * frames as a face would play them, into morph weights (and joint rotations) at `fps`. */
    const fm_track *track;
    double fps;            /* samples per second, 1 to 1000; 0 means 30 */
    const char *name;      /* the mesh's and node's name; NULL: "face" */
    const fm_allocator *allocator; /* optional; copied; scratch only */
} fm_gltf_desc;

/* Fills *desc with defaults (struct_size set, action unit targets, morphs, text .gltf). */
FM_API void fm_gltf_desc_default(fm_gltf_desc *desc);

/* Writes the rig's mesh (positions, normals, UVs, triangulated), its morph targets
 * (position and normal deltas, sparse accessors where smaller; names in mesh.extras
 * .targetNames, as glTF's schema allows a target nothing but accessors) and, with a track, the
 * animation, baked in additive mode from the rig's muscles. FM_GLTF_BINARY: a GLB; otherwise a
 * .gltf whose buffer is embedded as a data: URI.
 * Returns FM_OK, FM_ERR_INVALID_ARG (NULL rig, struct_size, unknown flags or form, expressions,
 * visemes or a track over another rig, viseme or expression targets without them), FM_ERR_RANGE
 * (fps), FM_ERR_TOO_LARGE, FM_ERR_OUT_OF_MEMORY or FM_ERR_IO (write failed).
 * Thread-safe (the rig is only read). Allocates: scratch (one target's deltas at a
 * time; with a track, a face over the rig). */
FM_API fm_result fm_gltf_write(const fm_rig *rig, const fm_gltf_desc *desc, fm_write_fn write,
                               void *user, fm_error *err);
/* The same into files, all or nothing by fm_obj_save's rules: a path ending in ".glb" (any
 * case) or FM_GLTF_BINARY writes one GLB; otherwise `path` gets the JSON and the buffer goes to
 * a file beside it, the path's name with ".bin" for its extension, referred to by that name. */
FM_API fm_result fm_gltf_save(const fm_rig *rig, const fm_gltf_desc *desc, const char *path,
                              fm_error *err);

typedef struct fm_gltf_read_desc {
    uint32_t struct_size;          /* sizeof(fm_gltf_read_desc) */
    uint32_t mesh;                 /* which mesh of the file (default 0) */
    uint32_t primitive;            /* which primitive of it (default 0) */
    uint32_t flags;                /* 0 */
    uint64_t max_file_bytes;       /* 0: the default limit, 256 MiB, for each file read */
    const fm_allocator *allocator; /* optional; copied */
} fm_gltf_read_desc;

FM_API void fm_gltf_read_desc_default(fm_gltf_read_desc *desc);

/* Reads one mesh primitive of a .gltf (its buffers from data: URIs or files beside it) or .glb
 * file: POSITION, indices (or none: every three vertices), TEXCOORD_0 and triangles, into
 * *out_mesh; and, when out_shapes is not NULL, its morph targets' POSITION deltas as a muscle
 * layer over that mesh (additive, one FM_MUSCLE_SHAPE muscle per target, named from
 * mesh.extras.targetNames or "target_<i>"), to be destroyed before the mesh. Sparse accessors
 * and normalized integer components are read. Features it does not read are refused by name
 * with FM_ERR_UNSUPPORTED (KHR_draco_mesh_compression, KHR_mesh_quantization,
 * EXT_meshopt_compression, a mode other than triangles, any extension the file requires).
 * Triangles naming a vertex twice are dropped; TEXCOORD_0's v is turned to the mesh's (OBJ's)
 * convention, 1 - v; a target lists only the vertices it moves, with activations in [0, 1].
 * Errors carry "path:line:column: " for the JSON, "path: " with the accessor or buffer at fault
 * for the rest. Returns FM_OK, FM_ERR_INVALID_ARG, FM_ERR_IO, FM_ERR_PARSE, FM_ERR_UNSUPPORTED,
 * FM_ERR_INDEX_RANGE, FM_ERR_TOO_LARGE, any error of fm_mesh_create or fm_muscles_create, or
 * FM_ERR_OUT_OF_MEMORY; on failure both outputs are NULL. Thread-safe. Allocates: the mesh and
 * layer, and scratch. */
FM_API fm_result fm_gltf_load(const char *path, const fm_gltf_read_desc *desc, fm_mesh **out_mesh,
                              fm_muscles **out_shapes, fm_error *err);
/* The same from memory: a GLB, or glTF JSON whose buffers are all data: URIs (a file URI is
 * refused: there is no folder to read it from). name is used in messages (NULL: "<memory>"). */
FM_API fm_result fm_gltf_parse(const void *data, size_t size, const char *name,
                               const fm_gltf_read_desc *desc, fm_mesh **out_mesh,
                               fm_muscles **out_shapes, fm_error *err);

/* ---------------------------------------------------------------------------------------------
 * Idle motion: what a face does when no one animates it. A deterministic generator of blinks,
 * gaze saccades and fixations, slight brow motion and breathing, as action unit values of a
 * rig; the same seed and time always give the same values, on any machine.
 *
 * Which units it drives, by name (a unit the rig lacks is skipped, so a rig without gaze units
 * simply does not look around): AU45 (blinks; AU45L and AU45R where the rig has no AU45),
 * AU61, AU62, AU63 and AU64 (gaze left, right, up, down), AU1 and AU2 (brows), AU26 (breath:
 * the jaw drops a little on each breath). docs/manual.md section 15 gives the rates, the
 * distributions and the mixing rule. */

typedef struct fm_idle fm_idle;

#define FM_IDLE_NO_BLINKS 1u  /* flags: leave out the blinks, */
#define FM_IDLE_NO_GAZE 2u    /* the saccades and fixations, */
#define FM_IDLE_NO_BROWS 4u   /* the brow motion, */
#define FM_IDLE_NO_BREATH 8u  /* or the breathing */

typedef struct fm_idle_desc {
    uint32_t struct_size; /* sizeof(fm_idle_desc) */
    uint32_t seed;        /* any value; each seed gives its own motion */
    uint32_t flags;       /* FM_IDLE_NO_* */
    uint32_t reserved;    /* 0 */
    /* Blinks: the time from one blink's start to the next, uniform in [interval_min,
     * interval_max] seconds (default 2 and 10), each lasting [duration_min, duration_max] (0.1
     * and 0.4); half_blink_share of them (0.2) close the lid only part way (AU45 0.4 to 0.7). */
    float blink_interval_min, blink_interval_max;
    float blink_duration_min, blink_duration_max;
    float half_blink_share;
    /* Gaze: fixations of 0.3 to 2.5 s joined by saccades of about 40 ms, within gaze_range of
     * the gaze units' full value (default 0.25: about 9 degrees on the default rig). */
    float gaze_range;
    float brow_amplitude;   /* the brows' largest AU1/AU2 value (default 0.06) */
    float breath_amplitude; /* AU26 at the top of a breath (default 0.03); */
    float breath_period;    /* seconds per breath (default 4.5): each breath lasts the period
                               jittered by up to 15%, the breaths fitted to the duration */
    /* The span the schedule covers, in seconds (default 600, at most 86400); past it the motion
     * repeats. The events are drawn once, at create. */
    double duration;
    const fm_allocator *allocator; /* optional; copied */
} fm_idle_desc;

/* Fills *desc with the defaults above (struct_size set, seed 0, no flags). Thread-safe. */
FM_API void fm_idle_desc_default(fm_idle_desc *desc);

/* Builds an idle motion generator for the rig's action units (the rig is referenced and must
 * outlive it); desc NULL: the defaults. Returns FM_OK, or FM_ERR_INVALID_ARG (NULL,
 * struct_size, unknown flags, a
 * reserved field set), FM_ERR_NOT_FINITE, FM_ERR_RANGE (a minimum above its maximum; a
 * duration <= 0; blink_interval_min below blink_duration_max; a share or amplitude outside
 * [0, 1]; breath_period outside (0, duration]; duration outside (0, 86400], shorter than two
 * blink_interval_max, or no whole number of blink intervals; more than 2^20 blinks or
 * breaths: the message names the field and the range), FM_ERR_OUT_OF_MEMORY; on failure *out
 * is NULL. Thread-safe. Allocates: the generator. */
FM_API fm_result fm_idle_create(const fm_rig *rig, const fm_idle_desc *desc, fm_idle **out,
                                fm_error *err);

/* Destroys the generator (NULL is ignored); clear it from any face first
 * (fm_face_set_idle(face, NULL, 0, NULL)). */
FM_API void fm_idle_destroy(fm_idle *idle);

/* The idle motion's action unit values at `time` seconds (any finite time; negative times and
 * times past the duration wrap): count must be the rig's action unit count; units the
 * generator does not drive get 0. Every value lies in [0, 1].
 * Returns FM_OK, FM_ERR_INVALID_ARG (NULL, wrong count) or FM_ERR_NOT_FINITE, with nothing
 * written. Thread-safe: the generator never changes. Allocates: never. */
FM_API fm_result fm_idle_evaluate(const fm_idle *idle, double time, float *unit_values,
                                  uint32_t count);

/* One blink of the schedule, for tools and tests: index from 0 up to blink_count of
 * fm_idle_info. */
typedef struct fm_idle_blink {
    double start;    /* seconds */
    double duration; /* seconds, closing and opening */
    float depth;     /* the AU45 value at the blink's peak, a third of the way through it (the
                        lid closes faster than it opens): 1, or 0.4 to 0.7 for a half blink */
    uint32_t reserved;
} fm_idle_blink;

typedef struct fm_idle_info {
    uint32_t struct_size; /* set by the caller: sizeof(fm_idle_info) */
    uint32_t blink_count; /* in the schedule's duration */
    uint32_t fixation_count;
    uint32_t reserved;
    double duration;
    const fm_rig *rig;
} fm_idle_info;

/* Queries: FM_OK, FM_ERR_INVALID_ARG or FM_ERR_INDEX_RANGE. Thread-safe. Allocates: never. */
FM_API fm_result fm_idle_get_info(const fm_idle *idle, fm_idle_info *info);
FM_API fm_result fm_idle_get_blink(const fm_idle *idle, uint32_t index, fm_idle_blink *out);

/* ---------------------------------------------------------------------------------------------
 * Faces: one animated face over a rig. A face holds only its inputs and the muscle activations
 * they resolve to (no geometry); any number of faces share one rig.
 *
 * Mixing: each input is a value per channel, all 0 after creation or fm_face_reset:
 *   AU value a = the AU's own value + sum over expressions of (weight * the expression's value
 *   for that AU) + sum over ARKit shapes of (weight * the shape's term value for that AU);
 *   muscle activation = the muscle's own value + sum over AUs of (a * channel weight), then
 *   clamped to the muscle's range.
 * Everything before the clamp is linear, so in additive mode blending expressions blends their
 * displacements (rotations aside) until a muscle reaches the end of its range. */

typedef struct fm_face fm_face;

typedef struct fm_face_desc {
    uint32_t struct_size; /* sizeof(fm_face_desc) */
    /* The rig to animate, referenced. NULL (the default): the face builds the default rig
     * (fm_rig_create_default at `detail`), the built-in expressions and the default visemes,
     * owns them and destroys them with itself: a ready face in one call. */
    const fm_rig *rig;
    /* With a rig: the expression input, over the same rig, referenced (NULL: none). */
    const fm_expressions *expressions;
    uint32_t detail; /* without a rig: the built-in face's detail, 1 to 3 (0: 2) */
    uint32_t reserved; /* 0 */
    const fm_allocator *allocator; /* optional; copied; also builds what the face owns */
} fm_face_desc;

/* Fills *desc with defaults (struct_size set, no rig: a ready face). */
FM_API void fm_face_desc_default(fm_face_desc *desc);

/* Creates a face. desc may be NULL: the ready face on the built-in face, which can smile and
 * speak at once:
 *     fm_face *face;
 *     fm_face_create(NULL, &face, NULL);
 *     fm_face_set_expression(face, "smile", 0.8f, NULL);
 *     fm_face_evaluate(face, positions, 12); (vertex_count from fm_face_get_info)
 *     fm_face_destroy(face);
 * Returns FM_OK, FM_ERR_INVALID_ARG (NULL out, struct_size, expressions over another rig, a
 * detail above 3, a reserved field set) or FM_ERR_OUT_OF_MEMORY; on failure *out is NULL.
 * Thread-safe. Allocates: the face (a few floats per muscle, action unit and expression) and,
 * without a rig, what it builds. */
FM_API fm_result fm_face_create(const fm_face_desc *desc, fm_face **out, fm_error *err);

FM_API void fm_face_destroy(fm_face *face);

typedef struct fm_face_info {
    uint32_t struct_size; /* set by the caller: sizeof(fm_face_info) */
    uint32_t vertex_count;      /* of the rig's mesh: the size of an output buffer */
    uint32_t muscle_count;      /* inputs of each kind, in the order the bulk setters take */
    uint32_t action_unit_count;
    uint32_t expression_count;  /* 0 without expressions */
    uint32_t reserved;          /* 0 */
    const fm_rig *rig;
    const fm_mesh *mesh; /* the rig's mesh */
    const fm_expressions *expressions; /* NULL without expressions */
    /* The visemes of a face built without a rig (for fm_track_create); NULL otherwise. */
    const fm_phonemes *phonemes;
} fm_face_info;

/* Fills *info (set info->struct_size first). A query: FM_OK or FM_ERR_INVALID_ARG; thread-safe
 * while no thread changes the face. */
FM_API fm_result fm_face_get_info(const fm_face *face, fm_face_info *info);

/* Sets every input to 0 and clears the speech and idle inputs: the rest pose. Thread safety as the
 * setters below. Allocates: never. */
FM_API void fm_face_reset(fm_face *face);

/* Sets one input by name: an expression's weight in [0, 1], an action unit's value in [0, 1],
 * or a muscle's own value (within its activation range).
 * Returns FM_OK, FM_ERR_INVALID_ARG (NULL), FM_ERR_NOT_FOUND (the name; also when the face has
 * no expressions), FM_ERR_NOT_FINITE, FM_ERR_RANGE or FM_ERR_OUT_OF_MEMORY (an expression added
 * to the set after the face was created needs room), with the face unchanged and the reason in
 * err. Thread safety: one thread at a time per face, and not while the face is evaluated.
 * Allocates: only for expressions added after the face was created. */
FM_API fm_result fm_face_set_expression(fm_face *face, const char *name, float weight,
                                        fm_error *err);
FM_API fm_result fm_face_set_action_unit(fm_face *face, const char *name, float value,
                                         fm_error *err);
FM_API fm_result fm_face_set_muscle(fm_face *face, const char *name, float value, fm_error *err);

/* Sets every input of one kind at once, by index: count must equal the number of expressions,
 * action units or muscles. Checks as above; on any bad value nothing changes. */
FM_API fm_result fm_face_set_expressions(fm_face *face, const float *weights, uint32_t count,
                                         fm_error *err);
FM_API fm_result fm_face_set_action_units(fm_face *face, const float *values, uint32_t count,
                                          fm_error *err);
FM_API fm_result fm_face_set_muscles(fm_face *face, const float *values, uint32_t count,
                                     fm_error *err);

/* The ARKit input: FM_ARKIT_SHAPE_COUNT weights in Apple's order (fm_arkit_get_shape), each in
 * [0, 1], mixed into the action units like expressions (see Mixing above), through the terms
 * whose action units the rig has (the others are skipped: a rig without AU45L blinks no left
 * eye for eyeBlinkLeft). Checks and failure as the bulk setters. Allocates: never. */
FM_API fm_result fm_face_set_arkit(fm_face *face, const float *weights, uint32_t count,
                                   fm_error *err);

/* Speech input, set from a track at time t (fm_face_set_track: its action unit values, its
 * presence and, when the track has expression keys, the weights of the keyed expressions) or
 * directly (fm_face_set_speech: values as fm_track_evaluate gives them, presence in [0, 1];
 * phonemes NULL clears the speech input; values of action units no viseme uses are ignored).
 * phonemes and the track must be over the face's rig, and a track with keys over the face's
 * expression set. Mixing: on every muscle speech owns (fm_phonemes_owns_muscle), activation =
 * (1 - presence) * (what the other inputs give) + presence * (what the speech units give), each
 * side clamped to the muscle's range first, so speech takes the mouth while it talks and every
 * other muscle (a smile's cheeks, the brows, the lids) keeps what the other inputs say.
 * Returns FM_OK, FM_ERR_INVALID_ARG (NULL, another rig or set, wrong count),
 * FM_ERR_NOT_FINITE or FM_ERR_RANGE (a value outside [0, 1]), with the face unchanged.
 * The phonemes (a track's own, for fm_face_set_track) are referenced until the speech input
 * is cleared or replaced.
 * The keyed weights fm_face_set_track writes are the face's own expression weights: they stay
 * when the speech input is cleared, as if set by fm_face_set_expression; so do the ARKit
 * weights it writes, from a track with ARKit frames, as if set by fm_face_set_arkit.
 * Thread safety as the setters above. Allocates: only for expressions added after the face was
 * created. */
FM_API fm_result fm_face_set_track(fm_face *face, const fm_track *track, double time,
                                   fm_error *err);
/* Idle motion at time t (fm_idle_create over the face's rig; NULL clears it). Mixing: each
 * unit the generator drives gets its idle value added to what the expressions and the unit's
 * own value give, except the lid closers (AU43, AU45, AU46 and their sided forms), where the
 * larger of the two counts: a blink never fights a blink, a closed eye or a wink the caller
 * set. Speech owns the mouth as before (the idle breath gives way to speech's jaw while it
 * talks) and never the lids, so a blink during speech completes.
 * The generator is referenced until cleared or replaced.
 * Returns FM_OK, FM_ERR_INVALID_ARG (NULL face, a generator over another rig) or
 * FM_ERR_NOT_FINITE, with the face unchanged. Thread safety as the setters above.
 * Allocates: never. */
FM_API fm_result fm_face_set_idle(fm_face *face, const fm_idle *idle, double time,
                                  fm_error *err);

/* Points both eyes at `target` (3 floats, x y z), a point in the mesh's frame (the rest
 * positions' space), by the face's own values of the rig's gaze muscles (eye_yaw_l/_r and
 * eye_pitch_l/_r of the default and landmark rigs: fm_face_set_muscle's input), so gaze units
 * and idle saccades add to it. At rest each eye looks from its pivot (the eye_yaw rotation's)
 * along the normal of its two rotation axes, the face's forward direction on the default rig;
 * the angles are found so that this line, posed as the layer poses it, points at the target,
 * then limited to the muscles' ranges (35 degrees to either side, 30 up and down on the
 * default rig): *out_reached (may be NULL) is 1 when neither eye met a limit.
 * target NULL looks straight ahead (the values back to 0).
 * Returns FM_OK, FM_ERR_INVALID_ARG (NULL face), FM_ERR_NOT_FINITE, FM_ERR_RANGE (a target
 * at an eye's pivot) or FM_ERR_UNSUPPORTED (a rig without those rotation muscles), with the
 * face unchanged. Thread safety as the setters above. Allocates: never. */
FM_API fm_result fm_face_look_at(fm_face *face, const float *target, int32_t *out_reached,
                                 fm_error *err);
#ifdef FM_EXPERIMENTAL
FM_API fm_result fm_face_set_speech(fm_face *face, const fm_phonemes *phonemes,
                                    const float *unit_values, uint32_t count, float presence,
                                    fm_error *err);
#endif /* FM_EXPERIMENTAL */

/* The muscle activations the inputs resolve to (clamped): count must be the muscle count.
 * Returns FM_OK or FM_ERR_INVALID_ARG (NULL, wrong count). Thread-safe while no thread changes
 * the face's inputs. Allocates: never. */
FM_API fm_result fm_face_get_activations(const fm_face *face, float *out, uint32_t count);

/* Evaluates the face: positions as fm_muscles_evaluate, for [begin, end) in the range form.
 * Returns FM_OK, or FM_ERR_INVALID_ARG (NULL), FM_ERR_BAD_STRIDE, FM_ERR_MISALIGNED or
 * FM_ERR_INDEX_RANGE (the range form), with nothing written. Thread-safe: several threads
 * may evaluate one face at once (different ranges or buffers) as long as no thread changes its
 * inputs meanwhile.
 * Allocates: never. */
FM_API fm_result fm_face_evaluate(const fm_face *face, float *out, uint32_t stride);
FM_API fm_result fm_face_evaluate_range(const fm_face *face, uint32_t begin, uint32_t end,
                                        float *out, uint32_t stride);

/* Positions and unit normals of the face in one call: positions as fm_face_evaluate, normals
 * as fm_mesh_compute_normals of those positions, written at normals + i * normal_stride (the
 * same buffer as positions at another offset is fine, as in an interleaved vertex buffer).
 * Only the normals that the active muscles can change are computed; the others are the rest
 * normals the rig keeps, so the cost follows the moving area, and the result equals the whole
 * computation bit for bit.
 * Returns FM_OK, or FM_ERR_INVALID_ARG (NULL), FM_ERR_BAD_STRIDE or FM_ERR_MISALIGNED (either
 * buffer), with nothing written. Thread safety as fm_face_evaluate. Allocates: never. */
FM_API fm_result fm_face_evaluate_normals(const fm_face *face, float *positions,
                                          uint32_t position_stride, float *normals,
                                          uint32_t normal_stride);

/* fm_face_evaluate_normals for a frame that follows another in the same buffers, as a face
 * drawn frame after frame is: `previous` holds the count (= muscle count) activations of the
 * frame the normals buffer holds, as fm_face_get_activations gave them then (zeros for a buffer
 * at rest). Positions are written whole; of the normals, only those that the muscles whose
 * activation changed since `previous` can change are computed, the others are kept. When the
 * buffer held that frame's normals (from any function here that computes them), the result
 * equals fm_face_evaluate_normals bit for bit; a speaking face with a steady expression
 * recomputes only the mouth's. Keep one `previous` per buffer when drawing into several.
 * Returns FM_OK, or FM_ERR_INVALID_ARG (NULL, count not the muscle count), FM_ERR_BAD_STRIDE
 * or FM_ERR_MISALIGNED (either buffer), with nothing written. Thread safety as
 * fm_face_evaluate. Allocates: never. */
FM_API fm_result fm_face_update_normals(const fm_face *face, const float *previous,
                                        uint32_t count, float *positions,
                                        uint32_t position_stride, float *normals,
                                        uint32_t normal_stride);

#ifdef __cplusplus
}
#endif

#endif /* FACEMUSCLE_H */
