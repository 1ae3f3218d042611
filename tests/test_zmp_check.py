"""The three-mass ZMP against the ZMP of full multibody inverse dynamics on a planned walk."""

from lola_sim.studies.zmp_check import zmp_cross_check


def test_three_mass_zmp_follows_the_multibody_zmp_outside_heel_off_on_a_short_flat_walk():
    check = zmp_cross_check("flat_walk", "constant", dt=0.01, max_steps=3)
    assert check.samples > 300
    assert check.unconverged == 0
    assert check.rms_outside_heel_off <= check.max_outside_heel_off <= check.max
    # The three-mass model lumps each leg into one point: a few centimetres of ZMP error are expected while
    # the legs swing; more would mean the CoM plan and the robot disagree.
    assert check.max_outside_heel_off < 0.05
    # Averaged over a step the error is much smaller than its peaks: the CoM plan has no drift to speak of.
    assert 0.0 <= check.max_step_bias < 0.25 * check.max_outside_heel_off
