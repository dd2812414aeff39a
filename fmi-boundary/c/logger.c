/* The importer's fmi2CallbackLogger. It is variadic, which stable Rust cannot
 * define, so this shim formats the message and hands it to Rust together with the
 * component environment, which identifies the receiving instance. */
#include <stdarg.h>
#include <stdio.h>

extern void fmi_boundary_log_sink(void *environment, const char *instance_name, int status,
                                  const char *category, const char *message);

void fmi_boundary_logger(void *environment, const char *instance_name, int status,
                         const char *category, const char *format, ...) {
    char message[8192];
    va_list arguments;
    va_start(arguments, format);
    if (format == NULL) {
        message[0] = '\0';
    } else {
        vsnprintf(message, sizeof message, format, arguments);
    }
    va_end(arguments);
    fmi_boundary_log_sink(environment, instance_name, status, category, message);
}
