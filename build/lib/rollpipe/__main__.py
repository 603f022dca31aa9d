from rollpipe.cli import main

main()
