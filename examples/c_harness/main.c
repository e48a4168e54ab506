/* Example harness of the exported controller: reads a CSV of (reference_m, position_m)
   per line (a header line is skipped), runs ns_controller_step once per line and prints
   the command after the DAC (A), one per line, under the header "command_A".

   Build (from this folder; see README.md):
       nanostage export-c --out gen
       cc -std=c99 -O2 -Wall -Werror -pedantic -Igen main.c gen/nanostage_controller.c \
          -o harness -lm
       ./harness samples.csv > commands.txt

   The controller starts at rest at the first reference sample (ns_controller_init_at),
   as nanostage's simulation does. */
#include <stdio.h>

#include "nanostage_controller.h"

int main(int argc, char **argv)
{
    ns_controller c;
    FILE *in;
    char line[256];
    double reference_m, position_m;
    long row = 0;
    int started = 0;
    if (argc != 2) {
        fprintf(stderr, "usage: %s SAMPLES.csv (reference_m,position_m per line)\n", argv[0]);
        return 2;
    }
    in = fopen(argv[1], "r");
    if (in == NULL) {
        perror(argv[1]);
        return 1;
    }
    printf("command_A\n");
    while (fgets(line, sizeof line, in) != NULL) {
        ++row;
        if (sscanf(line, "%lf,%lf", &reference_m, &position_m) != 2) {
            if (row == 1) {
                continue; /* the header */
            }
            fprintf(stderr, "%s:%ld: expected reference_m,position_m\n", argv[1], row);
            fclose(in);
            return 1;
        }
        if (!started) {
            ns_controller_init_at(&c, reference_m);
            started = 1;
        }
        /* %.17g: every double printed reads back to itself */
        printf("%.17g\n", ns_controller_step(&c, reference_m, position_m));
    }
    fclose(in);
    return 0;
}
