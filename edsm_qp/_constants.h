/* Generated from edsm_qp/constants.py by its c_header() (setup.py); do not edit. */
#ifndef EDSM_QP_CONSTANTS_H
#define EDSM_QP_CONSTANTS_H
#define CODE_SOLVED (0)
#define CODE_SLACK (1)
#define CODE_SHORTCUT (2)
#define CODE_DEFER (3)
#define CODE_NONFINITE (4)
#define CODE_SOLVE (5)
#define GRAD_EPS (1e-12)
#define ROUNDOFF (1e-13)
#define INACTIVE (-1e+20)
#define SOLVER_INF (1e+30)
#define TINY (1e-300)
#define KKT_TOL (1e-11)
#define REG (1e-13)
#endif
