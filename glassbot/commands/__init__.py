"""One module per `glassbot` subcommand, each with `register(subparsers, common)`."""
