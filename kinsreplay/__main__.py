from kinsreplay.cli import main

main()
