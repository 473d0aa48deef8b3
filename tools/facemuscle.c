/* facemuscle: one command-line tool for the library (docs/tool.md is its manual).
 *
 * This file holds main, the dispatch to the subcommands (one file each), the messages and the
 * options the subcommands share. */
#include "tool.h"

#include <stdarg.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

static const char HELP[] =
    "usage: facemuscle [--version] [--help] SUBCOMMAND [options] [arguments]\n"
    "Pseudo-muscle facial animation from the command line (libfacemuscle %s).\n"
    "\n"
    "Subcommands:\n"
    "  info FILE        what a mesh, rig, landmarks or phoneme track file holds\n"
    "  render           one wire-frame picture of a face (PNG)\n"
    "  animate          an expression sequence or a phoneme track as GIF or MP4\n"
    "  rig MESH         rig a face mesh of your own from its landmarks; save the rig file\n"
    "  say \"TEXT\"       espeak-ng speaks the text and the face talks (frames, WAV, MP4)\n"
    "  sync WAV         lip sync from recorded speech: phoneme and Rhubarb tracks, frames, MP4\n"
    "  check FILE       validate a rig, track, landmarks or mesh file; list every problem\n"
    "  bake             bake the face into a glTF 2.0 file (mesh, morph targets, animation)\n"
    "  solve FRAMES     solve a landmark track for action units, muscles or ARKit weights\n"
    "  help SUBCOMMAND  the help of a subcommand (as SUBCOMMAND --help)\n"
    "\n"
    "Every subcommand takes --quiet (errors only) and -o for its output ('-': stdout); '-'\n"
    "as an input file reads stdin. Exit status: 0 success, 1 failure, 2 bad usage.\n";

typedef struct subcommand {
    const char *name;
    int (*run)(int argc, char **argv);
    const char *help;
} subcommand;

static const subcommand SUBCOMMANDS[] = {
    {"info", tool_info, TOOL_HELP_INFO},
    {"render", tool_render, TOOL_HELP_RENDER},
    {"animate", tool_animate, TOOL_HELP_ANIMATE},
    {"rig", tool_rig, TOOL_HELP_RIG},
    {"say", tool_say, TOOL_HELP_SAY},
    {"sync", tool_sync, TOOL_HELP_SYNC},
    {"check", tool_check, TOOL_HELP_CHECK},
    {"bake", tool_bake, TOOL_HELP_BAKE},
    {"solve", tool_solve, TOOL_HELP_SOLVE},
};
#define SUBCOMMAND_COUNT (sizeof SUBCOMMANDS / sizeof SUBCOMMANDS[0])

static const subcommand *find_subcommand(const char *name)
{
    for (size_t k = 0; k < SUBCOMMAND_COUNT; k++)
        if (strcmp(SUBCOMMANDS[k].name, name) == 0)
            return &SUBCOMMANDS[k];
    return NULL;
}

/* ---- Messages ---- */

static void vmessage(const char *sub, const char *format, va_list ap)
{
    fprintf(stderr, "facemuscle%s%s: ", sub ? " " : "", sub ? sub : "");
    vfprintf(stderr, format, ap);
    fputc('\n', stderr);
}

int tool_error(const char *sub, const char *format, ...)
{
    va_list ap;
    va_start(ap, format);
    vmessage(sub, format, ap);
    va_end(ap);
    return TOOL_FAIL;
}

int tool_usage(const char *sub, const char *format, ...)
{
    va_list ap;
    va_start(ap, format);
    vmessage(sub, format, ap);
    va_end(ap);
    fprintf(stderr, "Try 'facemuscle %s%s--help'.\n", sub ? sub : "", sub ? " " : "");
    return TOOL_USAGE;
}

void tool_note(const char *sub, int quiet, const char *format, ...)
{
    if (quiet)
        return;
    va_list ap;
    va_start(ap, format);
    vmessage(sub, format, ap);
    va_end(ap);
}

double tool_now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

int tool_wants_help(int argc, char **argv, const char *help)
{
    for (int i = 1; i < argc; i++) {
        if (strcmp(argv[i], "--") == 0)
            return 0;
        if (strcmp(argv[i], "-h") == 0 || strcmp(argv[i], "--help") == 0) {
            fputs(help, stdout);
            return 1;
        }
    }
    return 0;
}

/* ---- Shared options ---- */

void tool_options_init(tool_options *o, const char *sub)
{
    memset(o, 0, sizeof *o);
    o->sub = sub;
    o->detail = 2;
    o->width = 640;
    o->height = 360;
}

const char *tool_option_name(const char *arg, char *buf, size_t size)
{
    const char *eq = strchr(arg, '=');
    size_t n = eq && strncmp(arg, "--", 2) == 0 ? (size_t)(eq - arg) : strlen(arg);
    if (n >= size)
        n = size - 1;
    memcpy(buf, arg, n);
    buf[n] = '\0';
    return buf;
}

const char *tool_value(const tool_options *o, int argc, char **argv, int *i)
{
    const char *a = argv[*i], *eq = strncmp(a, "--", 2) == 0 ? strchr(a, '=') : NULL;
    if (eq)
        return eq + 1;
    if (*i + 1 < argc) {
        *i += 1;
        return argv[*i];
    }
    char name[64];
    tool_usage(o->sub, "%s needs a value", tool_option_name(a, name, sizeof name));
    return NULL;
}

/* NAME=VALUE (VALUE defaults to 1) into an input; 0 or TOOL_USAGE. */
static int parse_input(tool_options *o, const char *option, const char *value, int is_au)
{
    if (o->input_count == TOOL_MAX_INPUTS)
        return tool_usage(o->sub, "at most %d --expression and --au options", TOOL_MAX_INPUTS);
    tool_input *in = &o->inputs[o->input_count];
    const char *eq = strchr(value, '=');
    size_t n = eq ? (size_t)(eq - value) : strlen(value);
    if (n == 0 || n >= sizeof in->name)
        return tool_usage(o->sub, "%s wants NAME or NAME=VALUE (got '%s')", option, value);
    memcpy(in->name, value, n);
    in->name[n] = '\0';
    in->value = 1.0f;
    in->is_action_unit = is_au;
    if (eq) {
        char *end;
        double v = strtod(eq + 1, &end);
        if (end == eq + 1 || *end != '\0' || !(v >= 0.0 && v <= 1.0))
            return tool_usage(o->sub, "%s wants a value from 0 to 1 after '=' (got '%s')", option,
                              value);
        in->value = (float)v;
    }
    o->input_count++;
    return 0;
}

int tool_option(tool_options *o, unsigned takes, int argc, char **argv, int *i)
{
    char name[64];
    tool_option_name(argv[*i], name, sizeof name);
    const char *v;
    if (strcmp(name, "--quiet") == 0 || strcmp(name, "-q") == 0) {
        o->quiet = 1;
        return 1;
    }
    if (strcmp(name, "-o") == 0 || strcmp(name, "--output") == 0) {
        if (!(v = tool_value(o, argc, argv, i)))
            return TOOL_USAGE;
        if (v[0] == '\0')
            return tool_usage(o->sub, "-o wants a path, or - for stdout");
        o->output = v;
        return 1;
    }
    if (takes & TOOL_TAKES_FACE) {
        const char **slot = strcmp(name, "--mesh") == 0        ? &o->mesh
                            : strcmp(name, "--landmarks") == 0 ? &o->landmarks
                            : strcmp(name, "--rig") == 0       ? &o->rig
                                                               : NULL;
        if (slot) {
            if (!(v = tool_value(o, argc, argv, i)))
                return TOOL_USAGE;
            *slot = v;
            return 1;
        }
        if (strcmp(name, "--detail") == 0) {
            if (!(v = tool_value(o, argc, argv, i)))
                return TOOL_USAGE;
            int d = cli_parse_int(v, 1, 3);
            if (d < 0)
                return tool_usage(o->sub, "--detail wants 1, 2 or 3 (got '%s')", v);
            o->detail = (unsigned)d;
            return 1;
        }
    }
    if (takes & TOOL_TAKES_INPUTS) {
        int au = strcmp(name, "--au") == 0;
        if (au || strcmp(name, "--expression") == 0) {
            if (!(v = tool_value(o, argc, argv, i)))
                return TOOL_USAGE;
            return parse_input(o, name, v, au) == 0 ? 1 : TOOL_USAGE;
        }
    }
    if ((takes & TOOL_TAKES_SIZE) && strcmp(name, "--size") == 0) {
        if (!(v = tool_value(o, argc, argv, i)))
            return TOOL_USAGE;
        if (cli_parse_size(v, 16, 4096, &o->width, &o->height) != 0)
            return tool_usage(o->sub, "--size wants WxH, each 16..4096 (got '%s')", v);
        return 1;
    }
    return 0;
}

int tool_parse_args(tool_options *o, unsigned takes, const tool_own_option *own, int argc,
                    char **argv, const char **operand, const char *what)
{
    for (int i = 1; i < argc; i++) {
        int taken = tool_option(o, takes, argc, argv, &i);
        if (taken == TOOL_USAGE)
            return TOOL_USAGE;
        if (taken)
            continue;
        char name[64];
        tool_option_name(argv[i], name, sizeof name);
        const tool_own_option *k = own;
        while (k && k->name && strcmp(k->name, name) != 0)
            k++;
        if (k && k->name) {
            if (k->flag)
                *k->flag = 1;
            else if (!(*k->value = tool_value(o, argc, argv, &i)))
                return TOOL_USAGE;
        } else if (!operand) {
            return tool_usage(o->sub, "unknown argument '%s'", argv[i]);
        } else if (argv[i][0] == '-' && argv[i][1] != '\0') {
            return tool_usage(o->sub, "unknown option '%s'", argv[i]);
        } else if (*operand) {
            return tool_usage(o->sub, "one %s at a time (got '%s' and '%s')", what, *operand,
                              argv[i]);
        } else {
            *operand = argv[i];
        }
    }
    return 0;
}

int tool_options_check(const tool_options *o)
{
    if (o->rig && (o->mesh || o->landmarks))
        return tool_usage(o->sub, "--rig takes the whole face: not with --mesh or --landmarks");
    if ((o->mesh != NULL) != (o->landmarks != NULL))
        return tool_usage(o->sub, "--mesh and --landmarks go together");
    return 0;
}

/* ---- main ---- */

int main(int argc, char **argv)
{
    if (argc < 2) {
        fprintf(stderr, HELP, fm_version_string());
        return TOOL_USAGE;
    }
    const char *a = argv[1];
    if (strcmp(a, "-h") == 0 || strcmp(a, "--help") == 0) {
        printf(HELP, fm_version_string());
        return TOOL_OK;
    }
    if (strcmp(a, "--version") == 0 || strcmp(a, "-V") == 0) {
        printf("facemuscle %s (libfacemuscle %s)\n", FM_VERSION_STRING, fm_version_string());
        return TOOL_OK;
    }
    if (strcmp(a, "help") == 0) {
        if (argc < 3) {
            printf(HELP, fm_version_string());
            return TOOL_OK;
        }
        const subcommand *s = find_subcommand(argv[2]);
        if (!s)
            return tool_usage(NULL, "no subcommand '%s'", argv[2]);
        fputs(s->help, stdout);
        return TOOL_OK;
    }
    const subcommand *s = find_subcommand(a);
    if (!s) {
        if (a[0] == '-')
            return tool_usage(NULL, "unknown option '%s' (options come after the subcommand)", a);
        return tool_usage(NULL, "no subcommand '%s'", a);
    }
    if (tool_wants_help(argc - 1, argv + 1, s->help))
        return TOOL_OK;
    return s->run(argc - 1, argv + 1);
}
