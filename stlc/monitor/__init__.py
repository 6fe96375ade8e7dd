"""The online monitor: the compiled engine, the Monitor, CSV traces, --follow and the plot."""
