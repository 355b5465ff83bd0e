from nprcli.cli.app import main

main()
