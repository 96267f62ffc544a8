/* The FMI 2.0 and FMI 1.0 loggers the master hands to every FMU. An FMU's message is a printf format with
 * variadic arguments, which ctypes cannot pass on to Python: this formats it and forwards the text to the
 * function the componentEnvironment names (fmi/logproxy.py). FMI 2.0 needs no globals: what to forward to
 * travels in that pointer. FMI 1.0's logger has no environment argument (only the component, unknown until
 * fmiInstantiateSlave returns, and the instance name), so its forward function is the one static of this file,
 * set once per process; the Python side routes by instance name.
 *
 * A message holding a %n conversion is forwarded as it stands and never formatted: %n writes through a
 * pointer the FMU never passed (issue 25: "%n" in a third-party FMU's message crashed the master). */
#include <stdarg.h>
#include <stdio.h>
#include <string.h>

#include "fmi2FunctionTypes.h"

typedef void (*Forward)(void *target, fmi2String instance, int status, fmi2String category, fmi2String text);

typedef struct {
    Forward forward;
    void *target;
} LogProxy;

/* True when `format` has a %n conversion ("%%" is a literal percent sign). */
static int writes_through_pointer(const char *format)
{
    const char *p = format;
    while ((p = strchr(p, '%')) != NULL) {
        p++;
        if (*p == '%') {
            p++;
            continue;
        }
        p += strspn(p, "-+ #0123456789.*'hlLqjzt");
        if (*p == 'n') return 1;
        if (*p == '\0') return 0;
    }
    return 0;
}

void vsj_log_proxy(fmi2ComponentEnvironment env, fmi2String instance, fmi2Status status, fmi2String category,
                   fmi2String message, ...)
{
    const LogProxy *proxy = (const LogProxy *)env;
    char text[4096];
    va_list args;
    if (proxy == NULL || proxy->forward == NULL) return;
    if (message == NULL) message = "";
    if (writes_through_pointer(message)) {
        proxy->forward(proxy->target, instance, (int)status, category, message);
        return;
    }
    va_start(args, message);
    vsnprintf(text, sizeof text, message, args);
    va_end(args);
    proxy->forward(proxy->target, instance, (int)status, category, text);
}

typedef void (*Forward1)(fmi2String instance, int status, fmi2String category, fmi2String text);

static Forward1 fmi1_forward = NULL;

void vsj_log1_set_forward(Forward1 forward) { fmi1_forward = forward; }

/* fmiCallbackLogger of FMI 1.0: (fmiComponent, fmiString instanceName, fmiStatus, fmiString category,
 * fmiString message, ...); fmiStatus is an enum, passed as an int. */
void vsj_log1_proxy(void *component, fmi2String instance, int status, fmi2String category, fmi2String message, ...)
{
    char text[4096];
    va_list args;
    (void)component;
    if (fmi1_forward == NULL) return;
    if (message == NULL) message = "";
    if (writes_through_pointer(message)) {
        fmi1_forward(instance, status, category, message);
        return;
    }
    va_start(args, message);
    vsnprintf(text, sizeof text, message, args);
    va_end(args);
    fmi1_forward(instance, status, category, text);
}

void *vsj_log1_proxy_address(void) { return (void *)(size_t)&vsj_log1_proxy; }

/* The logger's address for Python (ctypes takes the address of an exported function from here). */
void *vsj_log_proxy_address(void) { return (void *)(size_t)&vsj_log_proxy; }
