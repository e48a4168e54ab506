/* The plant side of nanostage's compiled loop in C (benchmarks/c_twin): the friction
   kernels friction/_kernels/lugre.py and gms.py, operation for operation. */
#ifndef NS_TWIN_PLANT_H
#define NS_TWIN_PLANT_H

/* friction codes of nanostage.friction._kernels */
enum { NS_STATIC = 0, NS_DAHL = 1, NS_LUGRE = 2, NS_ELASTOPLASTIC = 3, NS_GMS = 4 };

/* Friction (N) after one step of dt at held velocity v; advances the state s in place.
   p, s: the model's pack() and initial_state() layouts. */
double ns_step_lugre(const double *p, double *s, double v, double dt);
double ns_step_gms(const double *p, double *s, double v, double dt);

#endif
