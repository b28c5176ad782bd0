/* power.c: the MuJoCo sensor plugin "tubefold.power": the power of the constraint
 * forces (joint limits, contacts, equalities) and of the joint dampers on the motion,
 * and the kinetic energy,
 *
 *     sensordata = [qfrc_constraint . qvel, qfrc_damper . qvel [W], T [J]],
 *
 * at the acceleration stage of mj_forward (each step's start in mj_step).  The time
 * integral of each power is the work those forces do: the energy book's lines for what
 * the stops and contacts and what the dampers take (docs/theory.md §14).  T is MuJoCo's
 * mj_energyVel at the data's state, computed here: after mj_step MuJoCo 4.1 keeps its
 * flag of the lazily computed kinetic energy set, so that the next step's e_kinetic
 * sensor holds the energy of the last integrator stage, not of the step's start.  No
 * attributes.
 */
#include <mujoco/mujoco.h>

#define PLUGIN_NAME "tubefold.power"
#define N_OUTPUTS 3

static int nstate(const mjModel *m, int instance)
{
    (void)m;
    (void)instance;
    return 0;
}

static int nsensordata(const mjModel *m, int instance, int sensor_id)
{
    (void)m;
    (void)instance;
    (void)sensor_id;
    return N_OUTPUTS;
}

static int init(const mjModel *m, mjData *d, int instance)
{
    (void)m;
    d->plugin_data[instance] = 0;
    return 0;
}

static void reset(const mjModel *m, mjtNum *state, void *data, int instance)
{
    (void)m;
    (void)state;
    (void)data;
    (void)instance;
}

static void compute(const mjModel *m, mjData *d, int instance, int capability_bit)
{
    int i;
    (void)capability_bit;
    for (i = 0; i < m->nsensor; i++) {
        if (m->sensor_type[i] == mjSENS_PLUGIN && m->sensor_plugin[i] == instance) {
            mjtNum *out = d->sensordata + m->sensor_adr[i];
            out[0] = mju_dot(d->qfrc_constraint, d->qvel, m->nv);
            out[1] = mju_dot(d->qfrc_damper, d->qvel, m->nv);
            mj_energyVel(m, d);
            out[2] = d->energy[1];
        }
    }
}

mjPLUGIN_LIB_INIT(tubefold_power)
{
    mjpPlugin plugin;
    mjp_defaultPlugin(&plugin);
    plugin.name = PLUGIN_NAME;
    plugin.capabilityflags = mjPLUGIN_SENSOR;
    plugin.needstage = mjSTAGE_ACC;
    plugin.nattribute = 0;
    plugin.attributes = NULL;
    plugin.nstate = nstate;
    plugin.nsensordata = nsensordata;
    plugin.init = init;
    plugin.reset = reset;
    plugin.compute = compute;
    mjp_registerPlugin(&plugin);
}
