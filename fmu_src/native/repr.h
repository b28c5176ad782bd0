/* Python's repr() of a double: the shortest text that reads back as the same number
 * ("0.1", "1e-06", "nan", "-inf"), for the messages of the model and the FMI layers. */
#ifndef REPR_H
#define REPR_H

#if defined(__GNUC__) && !defined(_WIN32) && !defined(__CYGWIN__)
__attribute__((visibility("hidden")))
#endif
const char *model_repr(double v, char buf[32]);

#endif
