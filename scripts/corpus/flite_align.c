/* flite_align: synthesize sentences with a Debian flite voice and write, for each one,
 * the waveform and the synthesizer's own segment and word timings.
 *
 * Usage: flite_align VOICE JOBS OUTDIR
 *   VOICE   awb | rms | slt | kal16
 *   JOBS    lines "utt<TAB>duration_stretch<TAB>f0_mean_hz<TAB>text" (f0_mean_hz 0 = voice default)
 *   OUTDIR  gets OUTDIR/<utt>.wav (RIFF, the voice's own rate), OUTDIR/<utt>.seg
 *           ("end_s<TAB>phone" per segment, flite's phone names) and OUTDIR/<utt>.wrd
 *           ("start_s<TAB>end_s<TAB>word").
 *
 * The times are the Segment relation's "end" features after synthesis: the durations the
 * waveform generator was driven with (clustergen voices emit one 5 ms frame per
 * frame_advance up to each state's end; the diphone voice concatenates units to those
 * targets). make_training_corpus.sh checks the last end against the wave length.
 * Build: cc -O2 flite_align.c -lflite_cmu_us_{awb,rms,slt,kal16} -lflite_usenglish
 *        -lflite_cmulex -lflite -lm   (Debian package flite1-dev)
 */
#include <flite.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

cst_voice *register_cmu_us_awb(const char *voxdir);
cst_voice *register_cmu_us_rms(const char *voxdir);
cst_voice *register_cmu_us_slt(const char *voxdir);
cst_voice *register_cmu_us_kal16(const char *voxdir);

static int write_timings(cst_utterance *u, const char *seg_path, const char *wrd_path)
{
    FILE *seg = fopen(seg_path, "w");
    FILE *wrd = fopen(wrd_path, "w");
    cst_item *s, *w;
    if (seg == NULL || wrd == NULL) {
        if (seg) fclose(seg);
        if (wrd) fclose(wrd);
        return -1;
    }
    for (s = relation_head(utt_relation(u, "Segment")); s; s = item_next(s))
        fprintf(seg, "%.6f\t%s\n", item_feat_float(s, "end"), item_feat_string(s, "name"));
    for (w = relation_head(utt_relation(u, "Word")); w; w = item_next(w)) {
        cst_item *ws = item_as(w, "SylStructure");
        cst_item *first_syl, *last_syl, *first_seg, *last_seg, *prev_seg;
        float start_s, end_s;
        if (ws == NULL || (first_syl = item_daughter(ws)) == NULL)
            continue; /* a word that got no phones */
        last_syl = item_last_daughter(ws);
        first_seg = item_daughter(first_syl);
        last_seg = item_last_daughter(last_syl);
        if (first_seg == NULL || last_seg == NULL)
            continue;
        prev_seg = item_prev(item_as(first_seg, "Segment"));
        start_s = prev_seg ? item_feat_float(prev_seg, "end") : 0.0f;
        end_s = item_feat_float(item_as(last_seg, "Segment"), "end");
        fprintf(wrd, "%.6f\t%.6f\t%s\n", start_s, end_s, item_feat_string(w, "name"));
    }
    fclose(seg);
    fclose(wrd);
    return 0;
}

int main(int argc, char **argv)
{
    cst_voice *voice = NULL;
    FILE *jobs;
    char line[8192];
    int n_done = 0;

    if (argc != 4) {
        fprintf(stderr, "usage: flite_align VOICE JOBS OUTDIR\n");
        return 2;
    }
    flite_init();
    if (strcmp(argv[1], "awb") == 0) voice = register_cmu_us_awb(NULL);
    else if (strcmp(argv[1], "rms") == 0) voice = register_cmu_us_rms(NULL);
    else if (strcmp(argv[1], "slt") == 0) voice = register_cmu_us_slt(NULL);
    else if (strcmp(argv[1], "kal16") == 0) voice = register_cmu_us_kal16(NULL);
    if (voice == NULL) {
        fprintf(stderr, "flite_align: unknown voice '%s' (awb, rms, slt, kal16)\n", argv[1]);
        return 2;
    }
    jobs = fopen(argv[2], "r");
    if (jobs == NULL) {
        fprintf(stderr, "flite_align: cannot read job list '%s'\n", argv[2]);
        return 2;
    }
    while (fgets(line, sizeof line, jobs)) {
        char *utt = strtok(line, "\t");
        char *stretch = strtok(NULL, "\t");
        char *f0 = strtok(NULL, "\t");
        char *text = strtok(NULL, "\n");
        char path[4096], seg_path[4096], wrd_path[4096];
        cst_utterance *u;
        if (utt == NULL || stretch == NULL || f0 == NULL || text == NULL) {
            fprintf(stderr, "flite_align: malformed job line %d\n", n_done + 1);
            return 1;
        }
        feat_set_float(voice->features, "duration_stretch", (float)atof(stretch));
        if (atof(f0) > 0.0)
            feat_set_float(voice->features, "int_f0_target_mean", (float)atof(f0));
        else if (feat_present(voice->features, "int_f0_target_mean"))
            feat_remove(voice->features, "int_f0_target_mean");
        u = flite_synth_text(text, voice);
        if (u == NULL || utt_wave(u) == NULL) {
            fprintf(stderr, "flite_align: synthesis failed for %s\n", utt);
            return 1;
        }
        snprintf(path, sizeof path, "%s/%s.wav", argv[3], utt);
        snprintf(seg_path, sizeof seg_path, "%s/%s.seg", argv[3], utt);
        snprintf(wrd_path, sizeof wrd_path, "%s/%s.wrd", argv[3], utt);
        if (cst_wave_save_riff(utt_wave(u), path) != CST_OK_FORMAT
            || write_timings(u, seg_path, wrd_path) != 0) {
            fprintf(stderr, "flite_align: cannot write outputs of %s in %s\n", utt, argv[3]);
            return 1;
        }
        delete_utterance(u);
        n_done++;
    }
    fclose(jobs);
    fprintf(stderr, "flite_align: %s: %d utterances\n", argv[1], n_done);
    return 0;
}
