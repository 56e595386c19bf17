"""The numpy implementations the compiled physics core replaced: test oracles only."""
