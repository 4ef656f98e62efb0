/* lpvox.h: the C ABI of lpvox's real-time lip-sync (hand-written; src/capi.rs is the source).
 *
 * Build the library:
 *   cargo rustc --release --lib --no-default-features --features capi --crate-type cdylib
 * which makes target/release/liblpvox.so (Linux), liblpvox.dylib (macOS) or lpvox.dll (Windows).
 *
 * Push audio as it arrives (float samples, interleaved when there are several channels, any
 * block size), poll animation frames as soon as they are final: each is out within the
 * look-ahead plus one 10 ms analysis hop of its time. No function panics across the boundary:
 * failures return a negative code, and lpvox_last_error() says why. A stream is not thread
 * safe; use one per thread (or lock around it). */
#ifndef LPVOX_H
#define LPVOX_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

#define LPVOX_OK 0            /* success */
#define LPVOX_NO_FRAME 1      /* lpvox_live_poll: no frame is final yet */
#define LPVOX_ERR_ARGUMENT -1 /* a null pointer or an argument out of range */
#define LPVOX_ERR_INPUT -2    /* a NaN or infinite sample, or a push after finish */
#define LPVOX_ERR_INTERNAL -3 /* a bug in lpvox (a caught panic): free the stream */

typedef struct lpvox_live lpvox_live;

/* One animation frame. */
typedef struct lpvox_frame {
    uint64_t index;     /* animation frame number */
    double time_s;      /* its time, seconds: index / fps */
    char shape;         /* mouth shape: 'A'..'H' or 'X' (rest) */
    double weights[9];  /* weights of A, B, C, D, E, F, G, H, X (sum to 1), for blendshapes */
    double jaw_open;    /* face-track values, 0..1 */
    double lip_width;
    double lip_rounding;
    double lower_lip_tuck;
    double lip_closure;
    double emitted_at_s; /* seconds of audio pushed when the frame became final */
} lpvox_frame;

/* The message of the last failure on this thread ("" when none); valid until the next lpvox
 * call on this thread. */
const char *lpvox_last_error(void);

/* A stream over the built-in reference set. lookahead_ms 0..200 (80 is a good default),
 * sample_rate_hz of the pushed audio (converted internally), channels 1..64, fps 12..120.
 * NULL on failure. */
lpvox_live *lpvox_live_create(double lookahead_ms, uint32_t sample_rate_hz, uint32_t channels,
                              double fps);

/* Pushes count float samples (interleaved). LPVOX_OK, or LPVOX_ERR_INPUT for a NaN or
 * infinite sample (the samples before it were taken), or LPVOX_ERR_ARGUMENT. */
int lpvox_live_push(lpvox_live *live, const float *samples, size_t count);

/* Ends the stream: the remaining frames become final. */
int lpvox_live_finish(lpvox_live *live);

/* Writes the next final frame into *frame: LPVOX_OK, LPVOX_NO_FRAME, or a negative code. */
int lpvox_live_poll(lpvox_live *live, lpvox_frame *frame);

/* Frees a stream (NULL is ignored). */
void lpvox_live_free(lpvox_live *live);

#ifdef __cplusplus
}
#endif

#endif /* LPVOX_H */
