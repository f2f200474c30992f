"""The console scripts, one thin module each: parse the command line, call the layers below, print."""
