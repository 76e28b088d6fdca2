"""The choices the command line offers, apart from the modules that implement them (those import
python-control, which takes a second to load: ``dr-ugv --help`` must not wait for it). No import at all."""

__all__ = ['STRATEGIES', 'ANALYSIS_STRATEGIES']

# Wheel-speed loop strategies (dr_ugv_control.strategies).
STRATEGIES = ('fast', 'ic', 'ic-realign', 'mbdr')
# Those whose closed loop is analysed (lifting, frequency response, QFT: dr_ugv_control.loops).
ANALYSIS_STRATEGIES = ('fast', 'ic', 'mbdr')
