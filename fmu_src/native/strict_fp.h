/* strict_fp.h: no contraction of a * b + c into one fused multiply-add, whatever the
 * compiler's defaults.  The outputs must equal tubefold's (Python floats, one rounding
 * per operation) bit for bit, also when the sources are rebuilt with a build system's
 * defaults: fmpy's CMake project compiles C99 as gnu99, where GCC contracts (aarch64:
 * fmadd), and Apple's clang contracts within expressions.  The builder also passes
 * -ffp-contract=off.  Include before any function definition. */
#ifndef STRICT_FP_H
#define STRICT_FP_H

#if defined(__clang__)
#pragma STDC FP_CONTRACT OFF
#elif defined(__GNUC__)
#pragma GCC optimize("fp-contract=off")
#elif defined(_MSC_VER)
#pragma fp_contract(off)
#endif

#endif /* STRICT_FP_H */
