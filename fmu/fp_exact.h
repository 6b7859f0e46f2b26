/*
 * IEEE arithmetic, one rounding per operation: no fused multiply-add,
 * whatever the compiler flags.  The C code mirrors the Python model
 * operation by operation (tdcr_sys/robot.py, tdcr_sys/blocks.py) and must
 * give its bits; a contraction a*b+c -> fma(a, b, c) would not (gcc ignores
 * the standard pragma, hence its own).  No -ffast-math either.
 *
 * Every C file of the model includes this first, so that each is safe in
 * any translation unit that includes it, whichever comes first.
 */
#ifndef TDCR_FP_EXACT_H
#define TDCR_FP_EXACT_H

#if defined(__clang__)
#pragma STDC FP_CONTRACT OFF
#elif defined(__GNUC__)
#pragma GCC optimize("fp-contract=off")
#elif defined(_MSC_VER)
#pragma fp_contract(off)
#else
#pragma STDC FP_CONTRACT OFF
#endif

#endif /* TDCR_FP_EXACT_H */
