/* MuJoCo's mj_step with its fatal errors caught, for the ahead-of-time built tick (lola_sim.control.compiled.aot).
 *
 * The same steps as the LLVM IR guard of lola_sim/control/compiled/c_calls.py (the JIT build): save MuJoCo's
 * global error hook mju_user_error, set our own, setjmp, step; the hook copies MuJoCo's message and longjmps
 * back, and the guard gives the old hook back and returns 1. mj_step and mju_user_error come from the libmujoco
 * the mujoco package loaded, made global (RTLD_GLOBAL) before this extension loads. One simulating thread per
 * process: the hook is process-global while a step runs. MuJoCo is C, so the jump skips no destructor.
 */
#include <setjmp.h>
#include <string.h>

extern void (*mju_user_error)(const char *);
extern void mj_step(const void *m, void *d);

static jmp_buf lola_sim_jump;
static char lola_sim_message[1024]; /* mju_error formats at most 1000 characters */
static void (*lola_sim_saved_hook)(const char *);

static void lola_sim_on_mujoco_error(const char *text) {
    strncpy(lola_sim_message, text, sizeof lola_sim_message - 1);
    longjmp(lola_sim_jump, 1);
}

int lola_sim_guarded_mj_step(const void *m, void *d) {
    lola_sim_saved_hook = mju_user_error;
    mju_user_error = lola_sim_on_mujoco_error;
    if (setjmp(lola_sim_jump) == 0) {
        mj_step(m, d);
        mju_user_error = lola_sim_saved_hook;
        return 0;
    }
    mju_user_error = lola_sim_saved_hook;
    return 1;
}

const char *lola_sim_mujoco_error_message(void) { return lola_sim_message; }
