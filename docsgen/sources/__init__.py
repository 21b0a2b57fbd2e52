"""One module per source. Each defines

    COMMAND: str                      # what it runs, as a user would type it
    def produce(out: docsgen.output.Output) -> None

and is found by its module name (`python -m docsgen --only NAME`)."""
