// Closes the target region pair_isa.hpp opened (the last line of a traversal header).
#if defined(SPHARK_KERNEL_AVX2) || defined(SPHARK_KERNEL_AVX512)
#if defined(__clang__)
#pragma clang attribute pop
#else
#pragma GCC pop_options
#endif
#endif
