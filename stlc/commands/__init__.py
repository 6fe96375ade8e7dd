"""The subcommands of `stlc`, one module per stage of the pipeline; stlc.cli assembles them."""
