/* The crash report of an isolated run's child process (vsj_cosim/master/isolated.py, fmi/crashguard.py).
 *
 * A third-party FMU that crashes (SIGSEGV, SIGBUS, SIGFPE, SIGILL, abort) or calls exit() inside a call of
 * the master's ends the process that loaded it. Before it ends, this writes one report to a file the parent
 * reads: the signal (0 for exit()), the shared objects of the call stack in frame order (the parent names the
 * instance whose FMU binary comes first), the time the run had reached, then the bytes of the record arrays the
 * run was writing (the rows up to the crash): the compiled loop's one array, or the Python loop's one per type. Then the signal is raised again with its default
 * action, so the parent still sees the process die of it.
 *
 * The state is static, the one exception to this project's "no globals": a signal handler and an atexit
 * function receive no pointer of ours. Only one guard is armed per process (the isolated child). The handler
 * uses write(), sigaction(), raise() (async-signal-safe) and backtrace() / dladdr(), which are not on POSIX's
 * list but safe here: backtrace() is called once when the guard is armed, so that the unwinder it loads is in
 * place before any crash, and dladdr() only reads the loader's tables. */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <execinfo.h>
#include <signal.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#define MAX_FRAMES 128
#define MAX_OBJECTS 16
#define PATH_BYTES 1024
#define MAX_REGIONS 4

typedef struct {
    char magic[8];              /* "VSJCRSH1" */
    int32_t signal;             /* 0: exit() called while armed */
    int32_t n_objects;          /* shared objects listed below, in call-stack order, each once */
    double time;                /* the time the run had reached (set by the child while it steps) */
    uint64_t region_bytes[MAX_REGIONS]; /* bytes of each record array; they follow the header in this order */
    char objects[MAX_OBJECTS][PATH_BYTES];
} Report;

static int report_fd = -1;
static volatile sig_atomic_t armed = 0;
static volatile double reached = 0.0;
static const void *regions[MAX_REGIONS];
static size_t region_sizes[MAX_REGIONS];
static Report report;           /* static: no large frame on the (possibly alternate) stack */
static char alternate_stack[1 << 16];
static const int fatal_signals[] = {SIGSEGV, SIGBUS, SIGFPE, SIGILL, SIGABRT};

static void write_all(const void *data, size_t n)
{
    const char *p = (const char *)data;
    while (n > 0) {
        ssize_t w = write(report_fd, p, n);
        if (w <= 0) return;
        p += w;
        n -= (size_t)w;
    }
}

static void write_report(int sig)
{
    void *frames[MAX_FRAMES];
    int n, i, j;
    if (!armed || report_fd < 0) return;
    armed = 0;
    memset(&report, 0, sizeof report);
    memcpy(report.magic, "VSJCRSH1", 8);
    report.signal = sig;
    report.time = reached;
    n = backtrace(frames, MAX_FRAMES);
    for (i = 0; i < n && report.n_objects < MAX_OBJECTS; i++) {
        Dl_info info;
        int seen = 0;
        if (!dladdr(frames[i], &info) || info.dli_fname == NULL) continue;
        for (j = 0; j < report.n_objects; j++) {
            if (strncmp(report.objects[j], info.dli_fname, PATH_BYTES - 1) == 0) seen = 1;
        }
        if (!seen) strncpy(report.objects[report.n_objects++], info.dli_fname, PATH_BYTES - 1);
    }
    for (i = 0; i < MAX_REGIONS; i++) report.region_bytes[i] = regions[i] != NULL ? (uint64_t)region_sizes[i] : 0;
    write_all(&report, sizeof report);
    for (i = 0; i < MAX_REGIONS; i++) {
        if (regions[i] != NULL) write_all(regions[i], region_sizes[i]);
    }
}

static void on_fatal(int sig)
{
    struct sigaction dfl;
    write_report(sig);
    memset(&dfl, 0, sizeof dfl);
    dfl.sa_handler = SIG_DFL;
    sigemptyset(&dfl.sa_mask);
    sigaction(sig, &dfl, NULL);
    raise(sig);  /* pending while the handler runs; a fault re-executes its instruction and dies of it too */
}

#if defined(__GLIBC__)
/* The report, then the exit at once with the FMU's status: the exit handlers registered before the guard (C++
 * static destructors of libraries the parent loaded, joining threads the fork did not copy) may abort in this
 * child and hide exit()'s status behind a SIGABRT. */
static void on_exit_call(int status, void *unused)
{
    (void)unused;
    if (!armed) return;
    write_report(0);
    _exit(status);
}
#define REGISTER_EXIT_HANDLER() on_exit(on_exit_call, NULL)
#else
static void on_exit_call(void) { write_report(0); }
#define REGISTER_EXIT_HANDLER() atexit(on_exit_call)
#endif

/* Arm the guard: reports go to `fd` (a file the parent reads after the child ended). Returns 0, or -1 when a
 * handler could not be installed. */
int vsj_guard_arm(int fd)
{
    static int registered = 0;
    void *warm[4];
    stack_t ss;
    size_t i;
    report_fd = fd;
    (void)backtrace(warm, 4);  /* loads the unwinder now, not inside a signal handler */
    memset(&ss, 0, sizeof ss);
    ss.ss_sp = alternate_stack;
    ss.ss_size = sizeof alternate_stack;
    if (sigaltstack(&ss, NULL) != 0) return -1;  /* a stack overflow's handler needs a stack of its own */
    for (i = 0; i < sizeof fatal_signals / sizeof fatal_signals[0]; i++) {
        struct sigaction sa;
        memset(&sa, 0, sizeof sa);
        sa.sa_handler = on_fatal;
        sa.sa_flags = SA_ONSTACK;
        sigemptyset(&sa.sa_mask);
        if (sigaction(fatal_signals[i], &sa, NULL) != 0) return -1;
    }
    if (!registered) {
        if (REGISTER_EXIT_HANDLER() != 0) return -1;
        registered = 1;
    }
    armed = 1;
    return 0;
}

/* Record array `slot` (0 .. MAX_REGIONS - 1): its bytes are appended to a report. */
void vsj_guard_record(int slot, const void *data, size_t size)
{
    if (slot < 0 || slot >= MAX_REGIONS) return;
    regions[slot] = data;
    region_sizes[slot] = size;
}

void vsj_guard_time(double t) { reached = t; }

/* The child's work ended normally: an exit from here on is the child's own. */
void vsj_guard_disarm(void) { armed = 0; }

size_t vsj_guard_report_size(void) { return sizeof(Report); }
