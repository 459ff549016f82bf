"""The pytest plugin's fixtures, used as a user would: a HIL test of their own."""

pytest_plugins = ["pytester"]


def test_user_hil_test_runs_against_sim(pytester, avr_elf, bridge_binary):
    pytester.makepyfile(
        """
        def test_tracks(hil_session, hil_target):
            assert hil_target == "sim"
            result = hil_session(profile="paper", scenario="rect", controller="ah2", duration_s=1.0)
            assert result.ok and result.timing["steps"] == 100
            assert result.metrics["rms_position_error_m"] < 0.05
            from pathlib import Path

            assert isinstance(result.record, Path) and result.record.suffix == ".mcap"   # was a str
            assert result.record.exists()
        """
    )
    # the plugin is registered by the installed distribution (entry point pytest11)
    out = pytester.runpytest_subprocess("--hil-target", "sim")
    out.assert_outcomes(passed=1)
