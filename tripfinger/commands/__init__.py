"""The command line: the `tripfinger` parser and one module per subcommand."""
