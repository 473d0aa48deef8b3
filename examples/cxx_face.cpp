// fm-cxx: libfacemuscle from C++17.
//
// The library's header is plain C; this example wraps the handles it needs in a few lines of
// RAII of its own (std::unique_ptr with a deleter per handle type), turns failed calls into
// exceptions that carry the library's code and message, and evaluates into std::vector<float>.
// Nothing here is part of the library: copy what you need.
//
// What it does: makes a ready face (the built-in face with its own rig and expressions, in one
// call), blends it from neutral to a smile and prints how far the mouth corners move at each
// step; then builds the default rig and its expressions once, shows an error (an unknown
// expression name) arriving as an exception with the library's message, and drives two faces
// from that one shared rig.
//
// usage: fm-cxx          exit status 0 on success, 1 on any failure
#include <facemuscle/facemuscle.h>

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <memory>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

namespace fmx
{

// A failed libfacemuscle call: the fm_result code and the library's message.
class error : public std::runtime_error
{
  public:
    error(fm_result code, const std::string &message) : std::runtime_error(message), code_(code) {}
    fm_result code() const noexcept { return code_; }

  private:
    fm_result code_;
};

// Throws unless r is FM_OK. Creating functions and setters fill an fm_error with a message
// naming the call and the culprit; evaluation returns a bare code, for which the code's own
// description is the message.
inline void check(fm_result r, const fm_error *err = nullptr)
{
    if (r == FM_OK)
        return;
    std::string message = err && err->message[0] ? err->message : fm_result_string(r);
    throw error(r, message);
}

// One deleter per handle type, so a std::unique_ptr destroys each with its own function.
struct rig_deleter {
    void operator()(fm_rig *p) const noexcept { fm_rig_destroy(p); }
};
struct expressions_deleter {
    void operator()(fm_expressions *p) const noexcept { fm_expressions_destroy(p); }
};
struct face_deleter {
    void operator()(fm_face *p) const noexcept { fm_face_destroy(p); }
};
using rig_ptr = std::unique_ptr<fm_rig, rig_deleter>;
using expressions_ptr = std::unique_ptr<fm_expressions, expressions_deleter>;
using face_ptr = std::unique_ptr<fm_face, face_deleter>;

// A struct the library fills (fm_X_info) with its struct_size set, as every query wants it.
template <typename Info> Info info_of()
{
    Info info{};
    info.struct_size = sizeof info;
    return info;
}

inline fm_rig_info rig_info(const fm_rig &rig)
{
    fm_rig_info info = info_of<fm_rig_info>();
    check(fm_rig_get_info(&rig, &info));
    return info;
}

// The default rig over the built-in face (nullptr: every field its default).
inline rig_ptr make_default_rig()
{
    fm_rig *rig = nullptr;
    fm_error err{};
    check(fm_rig_create_default(nullptr, &rig, &err), &err);
    return rig_ptr(rig);
}

// The built-in expressions. The set refers to the rig: the rig must outlive it.
inline expressions_ptr make_default_expressions(const fm_rig &rig)
{
    fm_expressions *ex = nullptr;
    fm_error err{};
    check(fm_expressions_create(&rig, nullptr, &ex, &err), &err);
    return expressions_ptr(ex);
}

// The library takes NUL-terminated names; a std::string_view need not be one, so it is copied.
inline std::string c_name(std::string_view name) { return std::string(name); }

// One animated face: move-only, owns its fm_face. Made without a rig, it is the ready face,
// which builds and owns the default rig and expressions; made over a rig, it refers to the rig
// and the expression set, which must outlive it. Its setters may run on one thread at a time;
// evaluate() is const and may run on several threads at once while nobody changes the inputs.
class face
{
  public:
    face() { create(nullptr); }
    face(const fm_rig &rig, const fm_expressions *expressions)
    {
        fm_face_desc desc;
        fm_face_desc_default(&desc);
        desc.rig = &rig;
        desc.expressions = expressions;
        create(&desc);
    }

    void set_expression(std::string_view name, float weight)
    {
        fm_error err{};
        check(fm_face_set_expression(face_.get(), c_name(name).c_str(), weight, &err), &err);
    }
    void set_action_unit(std::string_view name, float value)
    {
        fm_error err{};
        check(fm_face_set_action_unit(face_.get(), c_name(name).c_str(), value, &err), &err);
    }
    void reset() noexcept { fm_face_reset(face_.get()); }

    // Packed x, y, z per vertex into a caller's vector (resized once, then reused).
    void evaluate(std::vector<float> &out) const
    {
        out.resize(3 * static_cast<size_t>(info_.vertex_count));
        check(fm_face_evaluate(face_.get(), out.data(), 3 * sizeof(float)));
    }
    std::vector<float> evaluate() const
    {
        std::vector<float> out;
        evaluate(out);
        return out;
    }

    const fm_rig &rig() const noexcept { return *info_.rig; }
    const fm_mesh &mesh() const { return *rig_info(*info_.rig).mesh; }
    const fm_face_info &info() const noexcept { return info_; }

  private:
    void create(const fm_face_desc *desc)
    {
        fm_face *f = nullptr;
        fm_error err{};
        check(fm_face_create(desc, &f, &err), &err);
        face_.reset(f);
        info_ = info_of<fm_face_info>();
        check(fm_face_get_info(f, &info_));
    }

    face_ptr face_;
    fm_face_info info_{}; // as made: its rig, vertex and input counts
};

inline uint32_t landmark(const fm_mesh &mesh, std::string_view name)
{
    uint32_t v = 0;
    fm_result r = fm_mesh_find_landmark(&mesh, c_name(name).c_str(), &v);
    if (r != FM_OK)
        throw error(r, "no landmark '" + std::string(name) + "'");
    return v;
}

} // namespace fmx

namespace
{

struct vec3 {
    float x, y, z;
};

vec3 at(const std::vector<float> &xyz, uint32_t v)
{
    return {xyz[3 * v], xyz[3 * v + 1], xyz[3 * v + 2]};
}

vec3 minus(vec3 a, vec3 b) { return {a.x - b.x, a.y - b.y, a.z - b.z}; }

float length(vec3 a) { return std::sqrt(a.x * a.x + a.y * a.y + a.z * a.z); }

constexpr float MM = 1000.0f; // the built-in face is in metres

void blend_to_smile()
{
    fmx::face face; // the ready face: built-in face, default rig and expressions
    const fm_face_info &info = face.info();
    std::printf("ready face: %u vertices, %u muscles, %u action units, %u expressions\n",
                info.vertex_count, info.muscle_count, info.action_unit_count,
                info.expression_count);
    const uint32_t left = fmx::landmark(face.mesh(), "mouth_corner_l");
    const uint32_t right = fmx::landmark(face.mesh(), "mouth_corner_r");
    const std::vector<float> rest = face.evaluate(); // all inputs 0: the rest pose
    std::vector<float> pose;
    std::printf("neutral -> smile, mouth corners moved from rest (mm; +x is the subject's left, "
                "+y up, +z toward the viewer):\n");
    std::printf("  step  smile   left (dx, dy, dz)         |left|  right (dx, dy, dz)        "
                "|right|\n");
    const int steps = 5;
    for (int s = 0; s <= steps; s++) {
        const float t = static_cast<float>(s) / steps;
        face.set_expression("neutral", 1.0f - t);
        face.set_expression("smile", t);
        face.evaluate(pose);
        const vec3 dl = minus(at(pose, left), at(rest, left));
        const vec3 dr = minus(at(pose, right), at(rest, right));
        std::printf("  %4d  %5.2f  (%+6.2f, %+6.2f, %+6.2f)  %6.2f  (%+6.2f, %+6.2f, %+6.2f)  "
                    "%6.2f\n",
                    s, t, dl.x * MM, dl.y * MM, dl.z * MM, length(dl) * MM, dr.x * MM, dr.y * MM,
                    dr.z * MM, length(dr) * MM);
    }
}

void unknown_expression(const fm_rig &rig, const fm_expressions &expressions)
{
    fmx::face face(rig, &expressions);
    face.set_expression("smile", 0.5f);
    const std::vector<float> before = face.evaluate();
    try {
        face.set_expression("grin", 1.0f);
        throw std::logic_error("setting an unknown expression did not fail");
    } catch (const fmx::error &e) {
        std::printf("unknown expression: caught fmx::error, code %d (%s): %s\n",
                    static_cast<int>(e.code()), fm_result_string(e.code()), e.what());
        if (e.code() != FM_ERR_NOT_FOUND)
            throw;
    }
    // A failed setter leaves the face as it was.
    if (face.evaluate() != before)
        throw std::logic_error("a failed setter changed the face");
    std::printf("  the face is unchanged after the failed call\n");
}

void two_faces_one_rig(const fm_rig &rig, const fm_expressions &expressions)
{
    const fm_mesh &mesh = *fmx::rig_info(rig).mesh;
    const uint32_t corner = fmx::landmark(mesh, "mouth_corner_l");
    const uint32_t chin = fmx::landmark(mesh, "chin");
    const uint32_t brow = fmx::landmark(mesh, "brow_inner_l");

    fmx::face happy(rig, &expressions), amazed(rig, &expressions);
    const std::vector<float> rest = happy.evaluate();
    happy.set_expression("smile", 1.0f);
    const std::vector<float> happy_pose = happy.evaluate();
    amazed.set_expression("surprise", 1.0f);
    amazed.set_action_unit("AU45", 0.5f); // half a blink on top
    const std::vector<float> amazed_pose = amazed.evaluate();

    std::printf("two faces, one rig (%u vertices, shared: %s):\n", happy.info().vertex_count,
                &happy.rig() == &amazed.rig() ? "yes" : "no");
    const char *names[3] = {"mouth_corner_l", "chin", "brow_inner_l"};
    const uint32_t points[3] = {corner, chin, brow};
    std::printf("  %-15s %10s %10s   (mm from rest)\n", "landmark", "smile", "surprise");
    for (int i = 0; i < 3; i++) {
        const float a = length(minus(at(happy_pose, points[i]), at(rest, points[i]))) * MM;
        const float b = length(minus(at(amazed_pose, points[i]), at(rest, points[i]))) * MM;
        std::printf("  %-15s %10.2f %10.2f\n", names[i], a, b);
    }
    // Faces hold only their own inputs: changing one never moves the other.
    if (happy.evaluate() != happy_pose || &happy.rig() != &amazed.rig())
        throw std::logic_error("one face's inputs changed another face");
    std::printf("  each face keeps its own inputs; the rig is shared and never changes\n");
}

} // namespace

int main(int argc, char **argv)
{
    if (argc > 1) {
        std::fprintf(stderr, "usage: %s\n(takes no arguments: it prints what it does)\n", argv[0]);
        return 2;
    }
    try {
        std::printf("libfacemuscle %s from C++17\n", fm_version_string());
        blend_to_smile();
        // Owners are declared in order of dependence, so they are destroyed in reverse:
        // faces (inside the functions), then the expression set, then the rig.
        const fmx::rig_ptr rig = fmx::make_default_rig();
        const fmx::expressions_ptr expressions = fmx::make_default_expressions(*rig);
        const fm_rig_info info = fmx::rig_info(*rig);
        fm_expressions_info set = fmx::info_of<fm_expressions_info>();
        fmx::check(fm_expressions_get_info(expressions.get(), &set));
        std::printf("default rig for the faces below: %u vertices, %u muscles, %u action units, "
                    "%u expressions\n",
                    info.vertex_count, info.muscle_count, info.action_unit_count,
                    set.expression_count);
        unknown_expression(*rig, *expressions);
        two_faces_one_rig(*rig, *expressions);
        return 0;
    } catch (const fmx::error &e) {
        std::fprintf(stderr, "fm-cxx: libfacemuscle error %d: %s\n", static_cast<int>(e.code()),
                     e.what());
    } catch (const std::exception &e) {
        std::fprintf(stderr, "fm-cxx: %s\n", e.what());
    }
    return 1;
}
