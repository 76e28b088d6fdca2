"""Names shared across the packages, apart from the modules that use them: the choices the command line
offers (the modules that implement them import python-control, which takes a second to load: ``dr-ugv
--help`` must not wait for it) and the run-integrity topics. No import at all."""

__all__ = ['STRATEGIES', 'ANALYSIS_STRATEGIES', 'PUBLISH_COUNTS', 'HELD_REPORTS', 'PROGRESS', 'RUN_OUTCOME']

# Wheel-speed loop strategies (dr_ugv_control.strategies).
STRATEGIES = ('fast', 'ic', 'ic-realign', 'mbdr')
# Those whose closed loop is analysed (lifting, frequency response, QFT: dr_ugv_control.loops).
ANALYSIS_STRATEGIES = ('fast', 'ic', 'mbdr')

# The topics of run integrity (docs/architecture.md), read by nodes, runner, recorder and bag analysis alike.
# Every node says here, when it stops, how many messages it published on each topic.
PUBLISH_COUNTS = '/publish_counts'
# A recorder says here which nodes' reported messages it holds (a DiagnosticStatus, a value per node).
HELD_REPORTS = '/recorder/held_reports'
# A recorder says here the newest period of which it holds every per-period message (not recorded).
PROGRESS = '/recorder/progress'
# Said by the runner once the run has ended, before the recorder closes: goal, duration_limit or aborted.
RUN_OUTCOME = '/run_outcome'
