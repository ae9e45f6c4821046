/*
 * sample_line.h: the examples' input, one sample per line, "x_ref y_ref x y theta phi", read and checked.
 *
 * Blank lines and lines starting with '#' are skipped. A line that is not six finite numbers is an
 * error: one message naming the line on stderr, so a replay never stops early without saying so.
 */
#ifndef UAVRIG_SAMPLE_LINE_H
#define UAVRIG_SAMPLE_LINE_H

#include <ctype.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define UAVRIG_SAMPLE_FIELDS 6
#define UAVRIG_SAMPLE_LINE_MAX 1024

/* The next sample of f into v: 1, 0 at the end of the input, -1 for a malformed line (reported on
   stderr as "<program>: line N: ..."). *line counts the lines read. */
static int uavrig_read_sample(FILE *f, const char *program, double v[UAVRIG_SAMPLE_FIELDS], long *line)
{
    char buf[UAVRIG_SAMPLE_LINE_MAX];
    while (fgets(buf, sizeof buf, f)) {
        char *p = buf, *end;
        int i;
        ++*line;
        if (!strchr(buf, '\n') && !feof(f)) {
            fprintf(stderr, "%s: line %ld: longer than %d characters\n", program, *line, UAVRIG_SAMPLE_LINE_MAX - 2);
            return -1;
        }
        buf[strcspn(buf, "\r\n")] = '\0';
        while (isspace((unsigned char)*p)) ++p;
        if (*p == '\0' || *p == '#') continue;
        for (i = 0; i < UAVRIG_SAMPLE_FIELDS; ++i) {
            v[i] = strtod(p, &end);
            if (end == p || !isfinite(v[i])) break;
            p = end;
        }
        while (isspace((unsigned char)*p)) ++p;
        if (i < UAVRIG_SAMPLE_FIELDS || *p != '\0') {
            fprintf(stderr, "%s: line %ld: expected %d finite numbers \"x_ref y_ref x y theta phi\", got \"%s\"\n",
                    program, *line, UAVRIG_SAMPLE_FIELDS, buf);
            return -1;
        }
        return 1;
    }
    return 0;
}

#endif
