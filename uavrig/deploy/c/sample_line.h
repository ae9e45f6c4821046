/*
 * sample_line.h: the examples' input, one sample per line, "x_ref y_ref x y theta phi", read and checked.
 *
 * Blank lines and lines starting with '#' are skipped (of any length). A line that is not six finite
 * numbers separated by white space is an error: one message naming the line on stderr, so a replay
 * never stops early without saying so.
 */
#ifndef UAVRIG_SAMPLE_LINE_H
#define UAVRIG_SAMPLE_LINE_H

#include <ctype.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>

#define UAVRIG_SAMPLE_FIELDS 6
#define UAVRIG_SAMPLE_LINE_MAX 1024

/* One line of f into buf (without its '\n'; a longer line is cut, *overflow set; a NUL byte sets *nul):
   1, or 0 at the end of the input. */
static int uavrig_get_line(FILE *f, char buf[UAVRIG_SAMPLE_LINE_MAX], int *overflow, int *nul)
{
    int ch;
    size_t n = 0;
    *overflow = *nul = 0;
    while ((ch = fgetc(f)) != EOF && ch != '\n') {
        if (ch == '\0') *nul = 1;
        if (n + 1 < UAVRIG_SAMPLE_LINE_MAX) buf[n++] = (char)(ch ? ch : ' ');
        else *overflow = 1;
    }
    buf[n] = '\0';
    if (n > 0 && buf[n - 1] == '\r') buf[--n] = '\0';
    return ch != EOF || n > 0 || *overflow || *nul;
}

/* The line as a message shows it: at most 60 characters, anything unprintable as '?'. */
static void uavrig_shown(const char *line, char out[64])
{
    size_t i, k = 0;
    for (i = 0; line[i] && k < 60; ++i) out[k++] = isprint((unsigned char)line[i]) ? line[i] : '?';
    if (line[i]) out[k++] = '.', out[k++] = '.', out[k++] = '.';
    out[k] = '\0';
}

/* The next sample of f into v: 1, 0 at the end of the input, -1 for a malformed line (reported on
   stderr as "<program>: line N: ..."). *line counts the lines read. */
static int uavrig_read_sample(FILE *f, const char *program, double v[UAVRIG_SAMPLE_FIELDS], long *line)
{
    char buf[UAVRIG_SAMPLE_LINE_MAX], shown[64];
    int overflow, nul;
    while (uavrig_get_line(f, buf, &overflow, &nul)) {
        char *p = buf, *end;
        int i;
        ++*line;
        while (isspace((unsigned char)*p)) ++p;
        if (*p == '#' || (*p == '\0' && !nul)) continue; /* a comment or a blank line */
        uavrig_shown(buf, shown);
        if (overflow || nul) {
            fprintf(stderr, "%s: line %ld: %s (\"%s\")\n", program, *line,
                    nul ? "holds a NUL byte" : "longer than 1023 characters", shown);
            return -1;
        }
        for (i = 0; i < UAVRIG_SAMPLE_FIELDS; ++i) {
            if (i > 0 && !isspace((unsigned char)*p)) break; /* "0.5-0.5": numbers are separated by white space */
            v[i] = strtod(p, &end);
            if (end == p || !isfinite(v[i])) break;
            p = end;
        }
        while (isspace((unsigned char)*p)) ++p;
        if (i < UAVRIG_SAMPLE_FIELDS || *p != '\0') {
            fprintf(stderr, "%s: line %ld: expected %d finite numbers \"x_ref y_ref x y theta phi\", got \"%s\"\n",
                    program, *line, UAVRIG_SAMPLE_FIELDS, shown);
            return -1;
        }
        return 1;
    }
    return 0;
}

#endif
