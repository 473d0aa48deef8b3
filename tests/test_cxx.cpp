// The public header must compile as C++ and link against the C library unchanged, also with
// its experimental blocks declared (FM_EXPERIMENTAL) and with the export macro overridden by the
// user (FM_API defined before the include). examples/cxx_face.cpp includes it plainly.
#define FM_EXPERIMENTAL
#define FM_API extern
#include "facemuscle/facemuscle.h"

#include <cstdio>
#include <cstring>

// FM_DEPRECATED is defined and usable on a declaration (this one is never called).
FM_DEPRECATED("only checks that the macro compiles") int fm_test_deprecated_declaration();

namespace
{

// The header kept the user's FM_API: compare its spelling at compile time.
#define TEST_STRING_(x) #x
#define TEST_STRING(x) TEST_STRING_(x)
constexpr bool same_text(const char *a, const char *b)
{
    return *a == *b && (*a == '\0' || same_text(a + 1, b + 1));
}
static_assert(same_text(TEST_STRING(FM_API), "extern"), "FM_API defined by the user was replaced");

// The result table gives the enum and its pinned values in C++ too.
static_assert(FM_OK == 0 && FM_ERR_INVALID_ARG == -1 && FM_ERR_MISALIGNED == -14,
              "result codes are pinned");

int failures = 0;

void expect(bool ok, const char *what)
{
    if (!ok) {
        std::printf("FAILED: %s\n", what);
        failures++;
    }
}

// A hand-made mesh and one linear muscle: vertex 0 sits at Po and moves by all of Pd - Po.
void linear_muscle_on_a_triangle()
{
    const float positions[] = {0, 0, 0, 1, 0, 0, 0, 1, 0};
    const uint32_t indices[] = {0, 1, 2};
    fm_mesh_desc desc;
    fm_mesh_desc_default(&desc);
    desc.vertex_count = 3;
    desc.positions = positions;
    desc.polygon_count = 1;
    desc.indices = indices;
    desc.index_count = 3;
    fm_mesh *mesh = nullptr;
    fm_error err;
    if (fm_mesh_create(&desc, &mesh, &err) != FM_OK) {
        std::printf("fm_mesh_create failed: %s\n", err.message);
        failures++;
        return;
    }
    fm_mesh_info info{};
    info.struct_size = sizeof info;
    expect(fm_mesh_get_info(mesh, &info) == FM_OK && info.vertex_count == 3 &&
               info.polygon_count == 1 && info.polygon_first[1] == 3,
           "fm_mesh_get_info describes the triangle");

    fm_muscle_desc muscle;
    fm_muscle_desc_default(&muscle, FM_MUSCLE_LINEAR);
    muscle.name = "pull";
    muscle.target[1] = 1.0f;
    muscle.radius = 2.0f;
    fm_muscles_desc layer_desc;
    fm_muscles_desc_default(&layer_desc);
    layer_desc.muscles = &muscle;
    layer_desc.muscle_count = 1;
    fm_muscles *layer = nullptr;
    if (fm_muscles_create(mesh, &layer_desc, &layer, &err) == FM_OK) {
        float out[9];
        const float activation = 1.0f;
        expect(fm_muscles_evaluate(layer, &activation, 1, out, 12) == FM_OK && out[1] == 1.0f,
               "vertex 0 moves by Pd - Po");
    } else {
        std::printf("fm_muscles_create failed: %s\n", err.message);
        failures++;
    }
    fm_muscles_destroy(layer);
    fm_mesh_destroy(mesh);
}

// The ready face (a NULL descriptor) and the experimental calls, reached from C++.
void ready_face_and_experimental_calls()
{
    fm_face *face = nullptr;
    fm_error err;
    if (fm_face_create(nullptr, &face, &err) != FM_OK) {
        std::printf("fm_face_create(NULL) failed: %s\n", err.message);
        failures++;
        return;
    }
    fm_face_info info{};
    info.struct_size = sizeof info;
    expect(fm_face_get_info(face, &info) == FM_OK && info.vertex_count > 0 &&
               info.phonemes != nullptr && info.expressions != nullptr,
           "the ready face has a mesh, visemes and expressions");

    fm_track *track = nullptr;
    expect(fm_track_create(info.phonemes, nullptr, &track, &err) == FM_OK &&
               fm_track_add_phoneme(track, 0.0, 0.2, FM_PHONEME_SIL + 1, 1.0f, &err) == FM_OK &&
               fm_track_forget_before(track, 10.0) == FM_OK,
           "fm_track_forget_before (experimental) is declared and runs");
    expect(fm_face_set_speech(face, nullptr, nullptr, 0, 0.0f, &err) == FM_OK,
           "fm_face_set_speech (experimental) with no phonemes clears the speech input");
    fm_track_destroy(track);
    fm_face_destroy(face);

    // The geoface block is declared too; a NULL descriptor means its defaults.
    fm_waters_desc waters;
    fm_waters_desc_default(&waters);
    expect(waters.struct_size == sizeof waters && waters.mode == FM_COMBINE_SEQUENTIAL,
           "fm_waters_desc_default (experimental) fills the descriptor");
    fm_mesh *mesh = nullptr;
    expect(fm_waters_load_face("/nonexistent/faceline.dat", "/nonexistent/index.dat", nullptr,
                               &mesh, &err) == FM_ERR_IO &&
               mesh == nullptr,
           "fm_waters_load_face (experimental) reports a missing file");
}

} // namespace

int main()
{
    if (fm_version_number() != FM_VERSION_NUMBER ||
        std::strcmp(fm_version_string(), FM_VERSION_STRING) != 0) {
        std::printf("version mismatch: header %s, library %s\n", FM_VERSION_STRING,
                    fm_version_string());
        return 1;
    }
    linear_muscle_on_a_triangle();
    ready_face_and_experimental_calls();
    return failures == 0 ? 0 : 1;
}
