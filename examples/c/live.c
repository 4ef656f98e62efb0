/* Reads a 16-bit PCM WAV file (or raw s16le mono 16 kHz with --raw) and prints the real-time
 * lip-sync's frames as they become final, pushing 10 ms blocks as a sound card would.
 *
 *   cargo rustc --release --lib --no-default-features --features capi --crate-type cdylib
 *   cc -Iinclude examples/c/live.c -Ltarget/release -llpvox -o live
 *   LD_LIBRARY_PATH=target/release ./live samples/slt-fox-16k-s16.wav
 */
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "lpvox.h"

static uint32_t le32(const unsigned char *b) {
    return (uint32_t)b[0] | (uint32_t)b[1] << 8 | (uint32_t)b[2] << 16 | (uint32_t)b[3] << 24;
}

static int print_frames(lpvox_live *live, long *count) {
    lpvox_frame f;
    int code;
    while ((code = lpvox_live_poll(live, &f)) == LPVOX_OK) {
        printf("%8.3f %c  A %.2f B %.2f C %.2f D %.2f E %.2f F %.2f G %.2f H %.2f X %.2f"
               "  jaw %.2f  (out at %.3f s)\n",
               f.time_s, f.shape, f.weights[0], f.weights[1], f.weights[2], f.weights[3],
               f.weights[4], f.weights[5], f.weights[6], f.weights[7], f.weights[8], f.jaw_open,
               f.emitted_at_s);
        (*count)++;
    }
    return code == LPVOX_NO_FRAME ? 0 : -1;
}

int main(int argc, char **argv) {
    if (argc < 2) {
        fprintf(stderr, "usage: %s FILE.wav | --raw FILE.raw\n", argv[0]);
        return 2;
    }
    int raw = strcmp(argv[1], "--raw") == 0;
    const char *path = raw ? (argc > 2 ? argv[2] : "") : argv[1];
    FILE *in = fopen(path, "rb");
    if (!in) {
        perror(path);
        return 1;
    }
    uint32_t rate = 16000, channels = 1;
    if (!raw) {
        /* RIFF/WAVE header, chunks up to "data"; only 16-bit PCM. */
        unsigned char h[12], c[8], fmt[40];
        if (fread(h, 1, 12, in) != 12 || memcmp(h, "RIFF", 4) || memcmp(h + 8, "WAVE", 4)) {
            fprintf(stderr, "%s: not a WAV file\n", path);
            return 1;
        }
        int have_fmt = 0;
        for (;;) {
            if (fread(c, 1, 8, in) != 8) {
                fprintf(stderr, "%s: no data chunk\n", path);
                return 1;
            }
            uint32_t size = le32(c + 4);
            if (!memcmp(c, "data", 4)) break;
            if (!memcmp(c, "fmt ", 4) && size >= 16 && size <= sizeof fmt) {
                if (fread(fmt, 1, size, in) != size) return 1;
                channels = (uint32_t)fmt[2] | (uint32_t)fmt[3] << 8;
                rate = le32(fmt + 4);
                if (fmt[0] != 1 || fmt[14] != 16) {
                    fprintf(stderr, "%s: only 16-bit PCM WAV\n", path);
                    return 1;
                }
                have_fmt = 1;
                if (size & 1) fgetc(in);
            } else {
                fseek(in, (long)(size + (size & 1)), SEEK_CUR);
            }
        }
        if (!have_fmt) {
            fprintf(stderr, "%s: no fmt chunk\n", path);
            return 1;
        }
    }
    lpvox_live *live = lpvox_live_create(80.0, rate, channels, 30.0);
    if (!live) {
        fprintf(stderr, "lpvox: %s\n", lpvox_last_error());
        return 1;
    }
    size_t block = (size_t)(rate / 100) * channels; /* 10 ms */
    int16_t *pcm = malloc(block * sizeof *pcm);
    float *samples = malloc(block * sizeof *samples);
    long frames = 0;
    size_t got;
    while ((got = fread(pcm, sizeof *pcm, block, in)) > 0) {
        for (size_t i = 0; i < got; i++) samples[i] = pcm[i] / 32768.0f;
        if (lpvox_live_push(live, samples, got) != LPVOX_OK || print_frames(live, &frames)) {
            fprintf(stderr, "lpvox: %s\n", lpvox_last_error());
            return 1;
        }
    }
    if (lpvox_live_finish(live) != LPVOX_OK || print_frames(live, &frames)) {
        fprintf(stderr, "lpvox: %s\n", lpvox_last_error());
        return 1;
    }
    lpvox_live_free(live);
    free(pcm);
    free(samples);
    fclose(in);
    fprintf(stderr, "%ld frames\n", frames);
    return frames > 0 ? 0 : 1;
}
